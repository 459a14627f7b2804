"""Writes src/tbtl_learner/test/data/golden_episodes.json: fixed (variant, W) inputs and the results they gave.

Run once, before a change to the simulation's hot path, with the code whose results are the
reference; ``test_rollout.py::test_results_equal_the_golden_episodes`` then checks that the
changed code gives the same trajectories bit for bit. Inputs: each family's imitation policy on
two source variants (balls caught, thrown into baskets, cups touched), a gentle random policy and
two violent ones. (The reference for the current file: the code after the speed-ups, checked equal
to the code before them on 120 random ball-in-cup episodes and on the ball-in-cup imitation search;
the task changes to throw and cast came after. Its results were re-recorded, on the same inputs, with
``--rerecord`` when the RBF basis's exp became the C library's (``network.libm_exp``):
numpy has an exp kernel of its own for AVX-512, the earlier results were recorded on machines with it,
and on a machine without it (AVX2) today's code gave them only to within 3e-11 relative, with the same
successes; there numpy's exp is the C library's, so the re-recorded results are those of before.)

``--rerecord``: keep the file's inputs (the imitation fits use LAPACK, whose kernels depend on the CPU)
and record their results on today's code.
"""

import json
import sys
from pathlib import Path

import numpy as np

from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import source_variants

OUT = Path(__file__).parent / "data" / "golden_episodes.json"


def trajectory_digest(trajectory) -> list[float]:
    """Sums that change with any bit of the trajectory (ee, ball, actions)."""
    return [
        float(np.nansum(trajectory.ee_position)), float(np.nansum(trajectory.ball_position)),
        float(np.nansum(trajectory.ball_velocity)), float(np.nansum(trajectory.actions)),
    ]


def main() -> None:
    rollout = InProcessRollout()
    if "--rerecord" in sys.argv[1:]:
        cases = [(r["family"], r["source_index"], np.array(r["weights"])) for r in json.loads(OUT.read_text())]
    else:
        cases = new_cases(rollout)
    records = []
    for family, index, weights in cases:
        episode = rollout(source_variants(family)[index], weights)
        records.append({
            "family": family, "source_index": index, "weights": weights.tolist(),
            "cost": episode.result.cost, "success": episode.result.success,
            "digest": trajectory_digest(episode.trajectory),
        })
        print(family, index, episode.result.cost, episode.result.success)
    OUT.write_text(json.dumps(records, indent=1) + "\n")


def new_cases(rollout: InProcessRollout) -> list[tuple]:
    """(family, source index, W) of the golden inputs: imitation fits, a gentle and two violent random policies."""
    rng = np.random.default_rng(7)
    cases = []
    for family in FAMILIES:
        for index in (0, 5):
            variant = source_variants(family)[index]
            weights = imitation_policy(variant, rollout.world, 0)
            cases.append((family, index, weights))
        random = np.zeros((28, 2))
        random[:26] = rng.normal(0.0, 0.15, (26, 2))
        random[26], random[27] = 300.0, 30.0
        cases.append((family, 1, random))
        for _ in range(2):  # violent motion: large Theta, random gains (the ball flies far and fast)
            wild = np.zeros((28, 2))
            wild[:26] = rng.normal(0.0, 0.3, (26, 2))
            wild[26], wild[27] = rng.uniform(50, 2000, 2), rng.uniform(5, 100, 2)
            cases.append((family, 2, wild))
    return cases


if __name__ == "__main__":
    main()
