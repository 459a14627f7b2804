#!/usr/bin/env python3
"""Benchmark of a study's runs on the process pool, two ways side by side in one run (the machines are noisy).

* by generation: one run after another, each generation's rollouts spread over the pool's workers
  (``ProcessPoolEvaluator.evaluate``; a barrier per generation, the learner's own work in the parent while
  the workers wait, every rollout's job and result shipped between processes);
* whole runs: each run in one worker with that worker's world (``ProcessPoolEvaluator.map_runs``, what the
  transfer study and the tuning records use);
* whole runs with every ball to the end: the same, every job's ``to_end`` on, so no catch family's ball stops at
  t_m (the engine as it ran before 2026-12-18; the runs must come out the same, ball-in-cup included).

The same runs every way: at the study's scale (4 targets, 1500 rollouts), on the tuning seeds (not the
study's), the pairs and methods below; it prints the wall times, their ratios, and whether every run's
total cost, policies and ball-in-cup at the end are identical.

Run: ``. scripts/setup.sh && python scripts/bench_study_runs.py [--workers 2] [--seeds 0 1]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import ProcessPoolEvaluator
from tbtl_learner.study.schema import FULL, METHODS, Scale, seed_targets, timed_learn
from tbtl_learner.study.transfer import study_sources

PAIRS = (("throw", "bic"), ("bic", "cast"), ("cast", "throw"), ("throw", "reach"))  # one target of each family
LABELS = ("direct", "tensor")


class _BallToEnd:
    """A worker's evaluator whose jobs all simulate the ball to the episode's end (``to_end`` on)."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def evaluate(self, jobs):
        return self.inner.evaluate([dataclasses.replace(job, to_end=True) for job in jobs])


def timed_learn_to_end(evaluator, *call):
    """timed_learn with every ball simulated to the end (module docstring)."""
    return timed_learn(_BallToEnd(evaluator), *call)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="tuning seeds (default 0 1)")
    parser.add_argument("--cache", default="out/sources", help="the study's cached sources (built if missing)")
    args = parser.parse_args()
    scale = Scale(**{**FULL.__dict__, "seeds": tuple(args.seeds)})
    pool = ProcessPoolEvaluator(args.workers)
    try:
        sources, _ = study_sources(scale, pool, sorted({s for s, _ in PAIRS}), LABELS, Path(args.cache))
        calls = [(seed_targets(target, scale.targets, seed), METHODS[label][0], scale.budget, seed,
                  sources[(source, "rbf_pd")], "rbf_pd", METHODS[label][2])
                 for source, target in PAIRS for label in LABELS for seed in args.seeds]
        print(f"{len(calls)} runs of {scale.budget} rollouts ({len(PAIRS)} pairs x {len(LABELS)} methods x "
              f"{len(args.seeds)} seeds), {args.workers} workers")
        started = time.perf_counter()
        by_generation = [timed_learn(pool, *call)[0] for call in calls]
        generation_s = time.perf_counter() - started
        started = time.perf_counter()
        whole = dict(pool.map_runs(timed_learn, calls))
        whole_s = time.perf_counter() - started
        started = time.perf_counter()
        to_end = dict(pool.map_runs(timed_learn_to_end, calls))
        to_end_s = time.perf_counter() - started
    finally:
        pool.close()

    def same(a, b) -> bool:
        return (a.total_cost == b.total_cost and np.array_equal(a.weights, b.weights)
                and np.array_equal(a.in_cup_at_end, b.in_cup_at_end))

    identical = all(same(whole[i][0], r) and same(to_end[i][0], r) for i, r in enumerate(by_generation))
    rollouts = len(calls) * scale.budget
    print(f"by generation:              {generation_s:.1f} s ({rollouts / generation_s:.0f} rollouts/s)")
    print(f"whole runs:                 {whole_s:.1f} s ({rollouts / whole_s:.0f} rollouts/s)")
    print(f"whole runs, balls to end:   {to_end_s:.1f} s ({rollouts / to_end_s:.0f} rollouts/s)")
    print(f"whole runs / by generation: {generation_s / whole_s:.2f}x; stopped balls / balls to the end: "
          f"{to_end_s / whole_s:.2f}x; every run identical (cost, policies, ball in cup): {identical}")


if __name__ == "__main__":
    main()
