#!/usr/bin/env python3
"""Every evaluation path a user can choose, side by side in one run, at 1 and 2 workers on the same jobs.

Paths: the in-process evaluator (one process, the reference); the process pool per generation on the sequential
and on the batched engine (what a learner's generation takes); the pool's whole runs (``map_runs``: a study's way,
here each call evaluates a chunk of the same jobs in a worker); Ray actors; the ROS worker pairs
(``scripts/ros_workers.sh N``: sim_node + policy_node pairs over DDS, lockstep). Per family, the jobs are
perturbations of an imitation policy on the family's target variants (balls to the end of the episode). Each rate
is the second of two evaluations of the jobs (the first builds every worker's scenes); "shipped" is the pickled
size of what the path returns per episode (ROS: the serialised EpisodeResult message of the action result).

    python scripts/bench_paths.py [--jobs 400] [--ros-jobs 12] [--families reach throw bic cast]
                                  [--paths inprocess pool-sequential pool-batched map_runs ray ros]
"""

from __future__ import annotations

import argparse
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.evaluation import InProcessEvaluator, ProcessPoolEvaluator, RolloutJob
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import source_variants, target_variants

ROOT = Path(__file__).resolve().parents[1]
PATHS = ("inprocess", "pool-sequential", "pool-batched", "map_runs", "ray", "ros")


def family_jobs(family: str, base: np.ndarray, count: int) -> list[RolloutJob]:
    """``count`` perturbations of ``base`` (0.3 search units) on the family's target variants in turn."""
    pc, rng = policy_class("rbf_pd"), np.random.default_rng(1)
    variants = target_variants(family)
    return [RolloutJob(variants[i % len(variants)], pc.repair(base + pc.row_scales * rng.normal(0, 0.3, pc.shape))[0])
            for i in range(count)]


def evaluate_chunk(evaluator, jobs: list[RolloutJob]):
    """A map_runs call: one chunk of jobs evaluated in a worker (with that worker's world)."""
    return evaluator.evaluate(jobs)


class MapRuns:
    """The pool's whole-run path as an evaluator: the jobs in chunks, each chunk one ``map_runs`` call."""

    def __init__(self, workers: int) -> None:
        self.pool, self.workers = ProcessPoolEvaluator(workers), workers

    def prepare(self, variants):
        return self.pool.prepare(variants)

    def evaluate(self, jobs):
        size = max(1, -(-len(jobs) // (4 * self.workers)))
        calls = [(jobs[i:i + size],) for i in range(0, len(jobs), size)]
        done = dict(self.pool.map_runs(evaluate_chunk, calls))
        return [r for i in range(len(calls)) for r in done[i]]

    def close(self):
        self.pool.close()


_running_pairs: set[int] = set()  # the process groups of the ROS pairs' scripts (each in a session of its own)


def _stop_pairs_and_exit(signum, _frame) -> None:
    """SIGTERM (kill, timeout): the ROS pairs are stopped as their script stops them (SIGINT), then this process
    ends at once (unwinding through rclpy's threads from a signal handler aborts the interpreter)."""
    for group in _running_pairs:
        os.killpg(group, signal.SIGINT)
    os._exit(128 + signum)


class RosPairs:
    """``workers`` sim+policy pairs started by scripts/ros_workers.sh on a domain of their own, and their evaluator."""

    def __init__(self, workers: int, domain: int) -> None:
        from tbtl_learner.ros.commander import init_context
        from tbtl_learner.ros.ros_evaluator import RosEvaluator

        env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        self.script = subprocess.Popen(["bash", str(ROOT / "scripts" / "ros_workers.sh"), str(workers)], env=env,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        _running_pairs.add(self.script.pid)
        os.environ["ROS_DOMAIN_ID"], os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = str(domain), "LOCALHOST"
        self.context = init_context(domain)
        self.inner = RosEvaluator([f"/w{k}" for k in range(workers)], context=self.context, server_timeout=60.0)

    def evaluate(self, jobs):
        return self.inner.evaluate(jobs)

    def close(self):
        import rclpy

        self.inner.close()
        rclpy.try_shutdown(context=self.context)
        os.killpg(self.script.pid, signal.SIGINT)
        self.script.wait(timeout=60)
        _running_pairs.discard(self.script.pid)


def make_path(path: str, workers: int, domain: int):
    if path == "inprocess":
        return InProcessEvaluator(engine="sequential")
    if path.startswith("pool-"):
        return ProcessPoolEvaluator(workers, engine=path.split("-", 1)[1])
    if path == "map_runs":
        return MapRuns(workers)
    if path == "ray":
        from tbtl_learner.engines.ray_evaluator import RayEvaluator

        return RayEvaluator(workers)
    return RosPairs(workers, domain)


def shipped_bytes(path: str, results) -> float:
    """What the path returns per episode: pickled results, or (ROS) the serialised result messages."""
    if path != "ros":
        return len(pickle.dumps(list(results), protocol=pickle.HIGHEST_PROTOCOL)) / len(results)
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    from tbtl_sim.ros.messages import to_result_message

    return float(np.mean([len(serialize_message(to_result_message(r, Time()))) for r in results]))


def rate(path: str, workers: int, jobs: list[RolloutJob], domain: int) -> tuple[float, float, list]:
    evaluator = make_path(path, workers, domain)
    try:
        if hasattr(evaluator, "prepare"):  # every scene built in every worker, so no timed chunk builds one
            evaluator.prepare(sorted({j.variant for j in jobs}, key=lambda v: v.parameters))
        evaluator.evaluate(jobs)  # and warm
        began = time.perf_counter()
        results = evaluator.evaluate(jobs)
        return len(jobs) / (time.perf_counter() - began), shipped_bytes(path, results), results
    finally:
        evaluator.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--jobs", type=int, default=400, help="jobs per family (every path but ROS)")
    parser.add_argument("--ros-jobs", type=int, default=12, help="jobs per family over ROS (lockstep: slow)")
    parser.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES))
    parser.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS))
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, _stop_pairs_and_exit)
    rollout = InProcessRollout()
    print(f"machine: {os.cpu_count()} cores; python {sys.version.split()[0]}; pid {os.getpid()} session "
          f"{os.getsid(0)} group {os.getpgrp()}; stdin {'a tty' if os.isatty(0) else os.readlink('/proc/self/fd/0')}")
    print(f"{'family':7s} {'path':16s} {'1 worker/s':>11s} {'2 workers/s':>12s} {'scaling':>8s} {'shipped B/ep':>13s} "
          f"{'equal J':>8s}", flush=True)
    domain = 90
    for family in args.families:
        base = imitation_policy(source_variants(family)[0], rollout.world, 0)
        jobs_of = {n: family_jobs(family, base, n) for n in {args.jobs, args.ros_jobs}}
        local = InProcessEvaluator(engine="sequential")  # the reference J (a scene per variant: closed after)
        references = {n: [r.cost for r in local.evaluate(jobs)] for n, jobs in jobs_of.items()}
        local.close()
        for path in args.paths:
            count = args.ros_jobs if path == "ros" else args.jobs
            jobs, reference = jobs_of[count], references[count]
            counts = (1,) if path == "inprocess" else (1, 2)
            measured = []
            for workers in counts:
                domain += 1
                measured.append(rate(path, workers, jobs, domain))
            equal = all([r.cost for r in m[2]] == reference for m in measured)
            two = f"{measured[1][0]:12.1f} {measured[1][0] / measured[0][0]:7.2f}x" if len(measured) > 1 else \
                f"{'-':>12s} {'-':>8s}"
            print(f"{family:7s} {path:16s} {measured[0][0]:11.1f} {two} {measured[-1][1]:13.0f} "
                  f"{'yes' if equal else 'NO':>8s}", flush=True)
    rollout.close()


if __name__ == "__main__":
    main()
