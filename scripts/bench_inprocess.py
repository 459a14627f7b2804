#!/usr/bin/env python3
"""Benchmark of in-process rollouts, measured side by side in one run (the machines are noisy).

1. Episodes per second on one core per family (5 s episodes, 240 Hz physics, 120 Hz control,
   each family's imitation policy on a source variant), next to the raw-physics bound: the same
   world reset the same way and stepped as often with no Python work per step (only
   ``stepSimulation``), and the step+read bound: the same plus the two calls per step that read
   the ball's state back (what any string model driven from Python needs). Ratio = rate / bound.
2. Scaling of the process-pool evaluator with 1 and 2 workers on the same batch of ball-in-cup
   jobs (distinct variants, so scene caching is exercised as in learning).

Run: ``. scripts/setup.sh && python scripts/bench_inprocess.py [--episodes N] [--batch M]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.evaluation import ProcessPoolEvaluator, RolloutJob
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import source_variants, target_variants


def rollout_rate(rollout: InProcessRollout, variant, weights, episodes: int) -> float:
    rollout(variant, weights)  # builds and caches the scene
    start = time.perf_counter()
    for _ in range(episodes):
        rollout(variant, weights)
    return episodes / (time.perf_counter() - start)


def raw_physics_rate(rollout: InProcessRollout, variant, episodes: int, read_ball: bool = False) -> float:
    """Episodes/s of the bare world: reset, then only ``stepSimulation`` per physics step (and, with
    ``read_ball``, the two calls that read the ball's state back, which a string or cup needs)."""
    world = rollout.world
    steps = round(5.0 / world.config.physics_period)
    world.reset(variant.scene())
    p = world._p
    ball = world._ball if read_ball else None
    start = time.perf_counter()
    for _ in range(episodes):
        world.reset(variant.scene())
        client = world._client
        for _ in range(steps):
            p.stepSimulation(physicsClientId=client)
            if ball is not None:
                p.getBasePositionAndOrientation(ball, physicsClientId=client)
                p.getBaseVelocity(ball, physicsClientId=client)
    return episodes / (time.perf_counter() - start)


def pool_rate(workers: int, jobs: list[RolloutJob]) -> float:
    evaluator = ProcessPoolEvaluator(workers)
    try:
        evaluator.evaluate(jobs)  # workers started, every scene built
        start = time.perf_counter()
        evaluator.evaluate(jobs)
        return len(jobs) / (time.perf_counter() - start)
    finally:
        evaluator.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=40, help="episodes per family and measurement")
    parser.add_argument("--batch", type=int, default=400, help="ball-in-cup jobs for the scaling measurement")
    args = parser.parse_args()
    rollout = InProcessRollout()
    print(f"machine: {os.cpu_count()} cores; 5 s episodes, 240 Hz physics, 120 Hz control")
    print(f"{'family':8s} {'episodes/s':>11s} {'raw bound/s':>12s} {'ratio':>6s} {'step+read bound/s':>18s} {'ratio':>6s}")
    weights_by_family = {}
    for family in FAMILIES:
        variant = source_variants(family)[0]
        weights = imitation_policy(variant, rollout.world, 0)
        weights_by_family[family] = weights
        rate = rollout_rate(rollout, variant, weights, args.episodes)
        bound = raw_physics_rate(rollout, variant, args.episodes)
        read_bound = raw_physics_rate(rollout, variant, args.episodes, read_ball=family != "reach")
        print(f"{family:8s} {rate:11.1f} {bound:12.1f} {rate / bound:6.2f} {read_bound:18.1f} {rate / read_bound:6.2f}",
              flush=True)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of this process: {rss:.0f} MiB")
    rng = np.random.default_rng(0)
    variants = target_variants("bic")
    base = weights_by_family["bic"]
    jobs = [
        RolloutJob(variants[i % len(variants)], base + np.vstack([rng.normal(0, 0.01, (26, 2)), np.zeros((2, 2))]))
        for i in range(args.batch)
    ]
    one = pool_rate(1, jobs)
    two = pool_rate(2, jobs)
    print(f"process pool, ball-in-cup, {args.batch} jobs: 1 worker {one:.1f} episodes/s, "
          f"2 workers {two:.1f} episodes/s, scaling {two / one:.2f}x")
    rollout.close()


if __name__ == "__main__":
    main()
