"""Reach -> Throw, the pair on which Shaped (ours) fails (0% in the study, seeds 2-6, while Tensor from a
random source gets 40% and Tensor-wide 45%): which of Shaped's options makes it fail. Tuning seeds 0-1 only;
each variant changes one option of SHAPED_OPTIONS (guard on, as the code runs it). Its baseline is the
`guard` variant of ../shaped_guard_seeds_0_1 on the same pair and seeds.

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_reach_throw_seeds_0_1/tune.py``; it keeps a
journal (runs.jsonl here) and resumes from it. Sources: the study's, cached in out/sources.
"""

import json
import time
from pathlib import Path

from tbtl_learner.core.learning import SHAPED_OPTIONS
from tbtl_learner.ros.evaluators import make_evaluator
from tbtl_learner.study.schema import FULL, Scale, learn, seed_targets
from tbtl_learner.study.transfer import study_sources
from tbtl_sim.core.families import FAMILIES

HERE = Path(__file__).parent
GUARDED = {**SHAPED_OPTIONS, "guard": True}
VARIANTS = {
    "random_start": {**SHAPED_OPTIONS, "s_init": "random", "guard": False},  # Tensor's start, no pick
    "wide": {**GUARDED, "sigma_l": 0.5},  # Tensor-wide's basis steps in the Tensor stage
    "complement_1": {**GUARDED, "complement_scale": 1.0},  # W stage not shaped
    "w_at_once": {**GUARDED, "tensor_share": 0.0},  # no Tensor stage
}
SEEDS = (0, 1)
PAIRS = (("reach", "throw"),)

if __name__ == "__main__":
    scale = Scale(**{**FULL.__dict__, "seeds": SEEDS})
    journal = HERE / "runs.jsonl"
    done = {(r["variant"], r["source"], r["target"], r["seed"]) for r in map(json.loads, journal.open())} \
        if journal.exists() else set()
    evaluator = make_evaluator("pool", 2)
    try:
        sources, _ = study_sources(scale, evaluator, FAMILIES, ("shaped",), Path("out/sources"), log=print)
        for source, target in PAIRS:
            for variant, options in VARIANTS.items():
                for seed in SEEDS:
                    if (variant, source, target, seed) in done:
                        continue
                    started = time.monotonic()
                    r = learn(seed_targets(target, scale.targets, seed), "shaped", scale.budget, seed, evaluator,
                              sources[(source, "rbf_pd")], **options)
                    row = {"variant": variant, "source": source, "target": target, "seed": seed,
                           "success_rate": r.success_rate, "total_cost": r.total_cost,
                           "rollouts": r.rollouts_used, "wall_s": time.monotonic() - started,
                           "task_total_cost": r.task_total_cost.tolist(), "task_rollouts": r.task_rollouts.tolist(),
                           "final_success": r.success.tolist(), "from_default": r.from_default.tolist()}
                    with journal.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    print(json.dumps(row), flush=True)
    finally:
        evaluator.close()
