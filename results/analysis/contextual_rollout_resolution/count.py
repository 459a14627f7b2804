"""The contextual study's fine-tuning runs again, counted rollout by rollout: how many rollouts until 90% of a
group's tasks have a successful incumbent, with the rollouts of a generation taken in turn over the tasks (the
learners' own order for a cut last generation). The study counts at the end of each generation, and one
generation of the W search is 16 rollouts per task: from a zero-shot start that already solves some tasks
its count can only be 4 (the zero-shot rollouts) or at least 68.

The runs are the study's (same learners, seeds, sources, zero-shot weights: results/study/contextual_*.npz;
deterministic), each stopped at the end of the generation in which the study counted its 90%; the script
checks that each run's count at generation ends equals the study's ``first_90_at`` (recorded in counts.json). The incumbent is the
learner's: each task's lowest-cost rollout so far.

Run (after ``. scripts/setup.sh``): ``python results/analysis/contextual_rollout_resolution/count.py``
(writes counts.json here; about 10k rollouts on 2 pool workers). The counter is the study's ``TurnCounter``
(it moved there after this run; the study now counts this way itself).
"""

import json
from pathlib import Path

from tbtl_learner.core.artifacts import load_contextual
from tbtl_learner.core.learning import LearnConfig, TransferLearner
from tbtl_learner.core.sources import imitation_sources, refined_sources
from tbtl_learner.ros.evaluators import make_evaluator
from tbtl_learner.study.contextual import FINE_TUNE, HELD_OUT_FIRST, TurnCounter, first_at
from tbtl_learner.study.schema import FULL
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import target_variants

HERE = Path(__file__).parent
STUDY = HERE.parents[1] / "study"
SHARE = 0.9
# the fine-tuning options of the study's run (2026-12-18, before focus_unsolved)
STUDY_OPTIONS = {"s_init": "given", "tensor_share": 0.0, "sigma_w": 0.5, "guard": False}


if __name__ == "__main__":
    # the generation-end counts of the study's run of 2026-12-18 before focus_unsolved (its contextual.json then,
    # commit 5e2437b), as this script recorded them in counts.json; the study's file now holds the later run
    recorded = json.loads((HERE / "counts.json").read_text())
    pool = make_evaluator("pool", 2)
    counts = {}
    try:
        for family in FAMILIES:
            imitation = imitation_sources(family, FULL.sources, cache="out/sources", log=None)
            skills = refined_sources(family, imitation, pool, FULL.refine_budget, cache="out/sources", log=None)
            held = target_variants(family)[HELD_OUT_FIRST:HELD_OUT_FIRST + FULL.contextual_variants]
            zero_shot = load_contextual(STUDY / f"contextual_{family}.npz").weights_for(held)
            counts[family] = []
            for g, start in enumerate(range(0, len(held), FULL.targets)):
                targets = held[start:start + FULL.targets]
                row = {}
                for method, config, starts in (
                        ("contextual", LearnConfig(method=FINE_TUNE, budget=FULL.budget, seed=g, **STUDY_OPTIONS),
                         zero_shot[start:start + FULL.targets]),
                        ("tensor", LearnConfig(method="tensor", budget=FULL.budget, seed=g), None)):
                    counter = TurnCounter(pool, targets, SHARE)
                    learner = TransferLearner(targets, config, skills, start_weights=starts)
                    # stopped at the generation end where the study's count (and so this one) is reached
                    result = learner.run(counter, should_stop=lambda r=learner: first_at(r.history, SHARE) is not None)
                    by_generation = first_at(result.history, SHARE)
                    committed = recorded[family][g][method]["first_90_at_generation"]
                    if by_generation != committed:
                        raise SystemExit(f"{family} group {g} {method}: this run reached 90% at generation end "
                                         f"{by_generation}, the study's run at {committed}: not the same run")
                    row[method] = {"first_90_at_generation": committed, "first_90_at_rollout": counter.reached_at}
                counts[family].append(row)
                print(family, g, {m: (r["first_90_at_generation"], r["first_90_at_rollout"]) for m, r in row.items()},
                      flush=True)
    finally:
        pool.close()
    (HERE / "counts.json").write_text(json.dumps(counts, indent=1) + "\n")
