"""Fine-tuning from the contextual weights with and without ``share_solved`` (a solved task's incumbent is rolled
out once on each unsolved task of its group; a task it beats restarts its W search from it), on tuning variants:
target variants 0-27 of BIC and casting in 7 groups of 4 (the contextual study holds out 28-47). Zero-shot starts
from the study's contextual weights (fitted to the sources alone); the fine-tuning learner is the study's
(``FINE_TUNE_OPTIONS``, focus_unsolved on). Counted by the study's ``TurnCounter``: rollouts until 90% of a
group's tasks have a successful incumbent, by rollout and by generation end; each run stops at that generation
end (or at the budget).

Run (after ``. scripts/setup.sh``): ``python results/tuning/contextual_share_solved/tune.py``; writes runs.json.
"""

import json
from pathlib import Path

import numpy as np

from tbtl_learner.core.artifacts import load_contextual, load_latent_skills
from tbtl_learner.core.learning import LearnConfig, TransferLearner
from tbtl_learner.ros.evaluators import make_evaluator
from tbtl_learner.study.contextual import FINE_TUNE, FINE_TUNE_OPTIONS, TurnCounter, first_at
from tbtl_learner.study.schema import FULL
from tbtl_sim.core.tasks import target_variants

HERE = Path(__file__).parent
ROOT = HERE.parents[2]

if __name__ == "__main__":
    pool = make_evaluator("pool", 2)
    runs = []
    try:
        for family in ("bic", "cast"):
            skills = load_latent_skills(ROOT / "out" / "sources" / f"{family}_refined_{FULL.sources}.npz")
            tuning = target_variants(family)[0:28]
            zero_shot = load_contextual(ROOT / "results" / "study" / f"contextual_{family}.npz").weights_for(tuning)
            for g, start in enumerate(range(0, len(tuning), FULL.targets)):
                targets = tuning[start:start + FULL.targets]
                for share in (False, True):
                    counter = TurnCounter(pool, targets)
                    learner = TransferLearner(targets, LearnConfig(
                        method=FINE_TUNE, budget=FULL.budget, seed=g, **{**FINE_TUNE_OPTIONS, "share_solved": share}),
                        skills, start_weights=zero_shot[start:start + FULL.targets])
                    result = learner.run(counter, should_stop=lambda r=learner: first_at(r.history) is not None)
                    runs.append({"family": family, "group": g, "share_solved": share,
                                 "zero_shot_success": float(np.mean(learner.history[0].task_success)),
                                 "first_90_at_generation": first_at(result.history),
                                 "first_90_at_rollout": counter.reached_at})
                    print(runs[-1], flush=True)
    finally:
        pool.close()
    (HERE / "runs.json").write_text(json.dumps(runs, indent=1) + "\n")
