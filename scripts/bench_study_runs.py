#!/usr/bin/env python3
"""Benchmark of a study's runs on the process pool, two ways side by side in one run (the machines are noisy).

* by generation: one run after another, each generation's rollouts spread over the pool's workers
  (``ProcessPoolEvaluator.evaluate``; a barrier per generation, the learner's own work in the parent while
  the workers wait, every rollout's job and result shipped between processes);
* whole runs: each run in one worker with that worker's world (``ProcessPoolEvaluator.map_runs``, what the
  transfer study and the tuning records use).

The same runs both ways: at the study's scale (4 targets, 1500 rollouts), on the tuning seeds (not the
study's), the pairs and methods below; it prints both wall times, their ratio, and whether every run's
total cost and policies are identical.

Run: ``. scripts/setup.sh && python scripts/bench_study_runs.py [--workers 2] [--seeds 0 1]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import ProcessPoolEvaluator
from tbtl_learner.study.schema import FULL, METHODS, Scale, seed_targets, timed_learn
from tbtl_learner.study.transfer import study_sources

PAIRS = (("throw", "bic"), ("bic", "cast"), ("cast", "throw"), ("throw", "reach"))  # one target of each family
LABELS = ("direct", "tensor")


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
    finally:
        pool.close()
    identical = all(whole[i][0].total_cost == r.total_cost and np.array_equal(whole[i][0].weights, r.weights)
                    for i, r in enumerate(by_generation))
    rollouts = len(calls) * scale.budget
    print(f"by generation: {generation_s:.1f} s ({rollouts / generation_s:.0f} rollouts/s)")
    print(f"whole runs:    {whole_s:.1f} s ({rollouts / whole_s:.0f} rollouts/s)")
    print(f"ratio: {generation_s / whole_s:.2f}x; every run identical: {identical}")


if __name__ == "__main__":
    main()
