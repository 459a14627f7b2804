#!/usr/bin/env python3
"""Roll out saved jobs the way every rollout ran when issue 13 was filed (commit bdef7a8, the last before its first
change): one episode at a time, ``run_episode`` on an ``ArmWorld`` with an ``RbfPdPolicy``, the ball simulated to the
end. Only calls that tbtl had then and has now, so ``scripts/bench_inprocess.py --baseline-tree DIR`` runs it on the
code of a checkout DIR (on PYTHONPATH) beside today's code. (On today's code the same calls take the float loop,
``ArmWorld.track``: it is the baseline only on a checkout of then.)

Run: ``python scripts/baseline_rollouts.py JOBS.npz OUT.npz``. JOBS holds ``family``, ``parameters`` (n x P) and
``weights`` (n x 28 x 2); every job is run once to build its scene, then once timed. OUT gets ``cost`` and
``success``; stdout one line: the timed seconds.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from tbtl_policy.core.network import RbfPdPolicy
from tbtl_sim.core.episode import run_episode
from tbtl_sim.core.physics import ArmWorld
from tbtl_sim.core.tasks import TaskVariant


def main() -> None:
    jobs_path, out_path = sys.argv[1:3]
    data = np.load(jobs_path)
    family = str(data["family"])
    jobs = [(TaskVariant(family, tuple(p)), w) for p, w in zip(data["parameters"], data["weights"])]
    world = ArmWorld()
    period = world.config.control_period
    for variant, weights in jobs:  # builds every scene
        run_episode(world, variant, RbfPdPolicy(weights, period))
    start = time.perf_counter()
    results = [run_episode(world, variant, RbfPdPolicy(weights, period)).result for variant, weights in jobs]
    elapsed = time.perf_counter() - start
    world.close()
    np.savez(out_path, cost=np.array([r.cost for r in results]), success=np.array([r.success for r in results]))
    print(elapsed)


if __name__ == "__main__":
    main()
