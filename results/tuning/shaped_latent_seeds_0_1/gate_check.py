"""The exact-source gate checked in README.md: each target's best exact source against its best latent-skill
reconstruction (L x3 U3[p]) of the same sources, on the tuning targets (seeds 0-1). Prints, per pair and seed,
the best cost of each per target. Run after ``. scripts/setup.sh``; sources from out/sources."""

from pathlib import Path

import numpy as np

from tbtl_learner.core.artifacts import load_latent_skills
from tbtl_learner.core.evaluation import ProcessPoolEvaluator, RolloutJob
from tbtl_learner.core.latent_skills import contract
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.study.schema import seed_targets
from tbtl_sim.core.families import FAMILIES

if __name__ == "__main__":
    pc = policy_class("rbf_pd")
    evaluator = ProcessPoolEvaluator(2)
    try:
        for source in FAMILIES:
            skills = load_latent_skills(Path("out/sources") / f"{source}_refined_16.npz")
            exact = [pc.repair(w)[0] for w in skills.source_weights]
            rebuilt = [pc.repair(contract(skills.latent, s))[0] for s in skills.source_task_weights]
            for target in FAMILIES:
                for seed in (0, 1):
                    targets = seed_targets(target, 4, seed)
                    results = evaluator.evaluate([RolloutJob(v, w) for v in targets for w in exact + rebuilt])
                    cost = np.array([r.cost for r in results]).reshape(len(targets), -1)
                    print(f"{source}->{target} seed {seed}: best exact {np.round(cost[:, :16].min(axis=1), 0)}, "
                          f"best reconstruction {np.round(cost[:, 16:].min(axis=1), 0)}", flush=True)
    finally:
        evaluator.close()
