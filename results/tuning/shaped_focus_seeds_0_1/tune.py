"""Shaped (ours) with LearnConfig.focus_unsolved (its W search pauses the targets already solved while some
fail), on all 16 pairs, tuning seeds 0-1; Shaped as it is (with its guard) is the journal of
../shaped_guard_seeds_0_1 (variant "guard"), checked here by re-running two of its units ("check").

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_focus_seeds_0_1/tune.py``; it keeps a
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
VARIANTS = {  # name: (method, options, the (source, target, seed) units it runs or None for all), in the order run
    "check": ("shaped", SHAPED_OPTIONS, {("cast", "throw", 0), ("bic", "reach", 1)}),
    "focus": ("shaped", {**SHAPED_OPTIONS, "focus_unsolved": True}, None),
    # from 2/3 and 5/6 of the budget on (Shaped's W search is its last half: "focus" pauses from the switch on)
    "focus67": ("shaped", {**SHAPED_OPTIONS, "focus_unsolved": True, "focus_from": 2 / 3}, None),
    "focus83": ("shaped", {**SHAPED_OPTIONS, "focus_unsolved": True, "focus_from": 5 / 6}, None),
}
SEEDS = (0, 1)

if __name__ == "__main__":
    scale = Scale(**{**FULL.__dict__, "seeds": SEEDS})
    journal = HERE / "runs.jsonl"
    done = {(r["variant"], r["source"], r["target"], r["seed"]) for r in map(json.loads, journal.open())} \
        if journal.exists() else set()
    evaluator = make_evaluator("pool", 2)
    try:
        sources, _ = study_sources(scale, evaluator, FAMILIES, ("shaped",), Path("out/sources"), log=print)
        for variant, (method, options, units) in VARIANTS.items():
            for target in FAMILIES:
                for source in FAMILIES:
                    for seed in SEEDS:
                        key = (variant, source, target, seed)
                        if key in done or (units is not None and key[1:] not in units):
                            continue
                        started = time.monotonic()
                        r = learn(seed_targets(target, scale.targets, seed), method, scale.budget, seed, evaluator,
                                  sources[(source, "rbf_pd")], **options)
                        row = {"variant": variant, "source": source, "target": target, "seed": seed,
                               "success_rate": r.success_rate, "total_cost": r.total_cost,
                               "rollouts": r.rollouts_used, "wall_s": time.monotonic() - started,
                               "task_total_cost": r.task_total_cost.tolist(), "task_rollouts": r.task_rollouts.tolist(),
                               "final_success": r.success.tolist(),
                               "from_default": None if r.from_default is None else r.from_default.tolist()}
                        with journal.open("a") as f:
                            f.write(json.dumps(row) + "\n")
                        print(json.dumps(row), flush=True)
    finally:
        evaluator.close()
