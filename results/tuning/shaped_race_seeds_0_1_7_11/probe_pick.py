"""The pick alone of one Shaped run (SHAPED_OPTIONS), with pick_race 0, 4 and 8: the rollouts it spent and each
target's start (a source's index, or the default); then the full matrix of penalised costs, targets x (16 sources,
the default), from a race whose round 2 tries every source everywhere.

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_race_seeds_0_1_7_11/probe_pick.py reach throw 7``.
Sources: the study's, cached in out/sources.
"""

import sys
from pathlib import Path

import numpy as np

from tbtl_learner.core.learning import SHAPED_OPTIONS, LearnConfig, TransferLearner
from tbtl_learner.ros.evaluators import make_evaluator
from tbtl_learner.study.schema import FULL, Scale, seed_targets
from tbtl_learner.study.transfer import study_sources


def pick(targets, sources, seed: int, budget: int, race: int, evaluator) -> tuple[TransferLearner, list]:
    """Run the pick phase only; return the learner and the cost matrix of each race round as it ended."""
    learner = TransferLearner(targets, LearnConfig(method="shaped", budget=budget, seed=seed,
                                                   **{**SHAPED_OPTIONS, "pick_race": race}), sources)
    rounds, next_round = [], learner._next_race_round

    def recording_next_round() -> bool:
        rounds.append(learner._pick_fitness.copy())
        return next_round()

    learner._next_race_round = recording_next_round
    while learner.phase == "pick":
        learner.step(evaluator)
    return learner, rounds


def starts(learner: TransferLearner) -> list:
    """Each target's start: the index of the source it starts from, or "default"."""
    chosen = learner.reference if getattr(learner, "reference", None) is not None else learner.task_weights
    return ["default" if d else next(j for j, p in enumerate(learner._picked) if np.array_equal(p, w))
            for w, d in zip(chosen, learner.from_default)]


if __name__ == "__main__":
    source, target, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
    scale = Scale(**{**FULL.__dict__, "seeds": (seed,)})
    evaluator = make_evaluator("inprocess")
    sources, _ = study_sources(scale, evaluator, (source,), ("shaped",), Path("out/sources"), log=None)
    targets = seed_targets(target, scale.targets, seed)
    for race in (0, 4, 8):
        learner, _ = pick(targets, sources[(source, "rbf_pd")], seed, scale.budget, race, evaluator)
        print(f"pick_race {race}: {learner.rollouts_used} rollouts, starts {starts(learner)}")
    _, rounds = pick(targets, sources[(source, "rbf_pd")], seed, scale.budget, 100, evaluator)
    np.set_printoptions(linewidth=200, precision=1, suppress=True)
    print("penalised cost, targets x (sources 0-15, default):")
    print(rounds[-1])
