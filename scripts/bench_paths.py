#!/usr/bin/env python3
"""Every evaluation path a user can choose, side by side in one run, at 1 and 2 workers on the same jobs.

Paths: the in-process evaluator (one process, the reference); the process pool per generation on the sequential
and on the batched engine (what a learner's generation takes); the pool's whole runs (``map_runs``: a study's way,
here each call evaluates a chunk of the same jobs in a worker); Ray actors; the ROS worker pairs
(``scripts/ros_workers.sh N``: sim_node + policy_node pairs over DDS, lockstep). Per family, the jobs are
perturbations of an imitation policy on the family's target variants (balls to the end of the episode).

A cell is ``--rounds`` rounds, each of which measures 1 worker, then 2 (the order swapped every other round), with
one evaluator open at a time: it is built, warmed (the paths with ``prepare`` build every worker's scenes and run a
few jobs; Ray and ROS evaluate the jobs once), then timed over whole evaluations of the jobs until
``--min-seconds`` have passed. A cell prints the median rate of each worker count,
the median of the rounds' ratios ("scaling": 2 workers' rate over 1 worker's in the same round) and their range:
on a shared machine one evaluation's ratio moved by up to 1.47 between runs. "shipped" is the pickled size of what
the path returns per episode (ROS: the serialised EpisodeResult message of the action result). For the ROS pairs it
also prints the cores one pair uses (its nodes' and this evaluator's CPU time over the wall time, 1 pair): two pairs
on 2 cores whose episodes cost the same CPU as one pair's run 2 / that many times one pair.

    python scripts/bench_paths.py [--jobs 400] [--ros-jobs 12] [--rounds 3] [--min-seconds 2]
                                  [--families reach throw bic cast]
                                  [--paths inprocess pool-sequential pool-batched map_runs ray ros]
"""

from __future__ import annotations

import argparse
import os
import pickle
import re
import resource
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
                                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                       start_new_session=True)
        _running_pairs.add(self.script.pid)
        # the script's line per pair: "[ros_workers] /wK: sim_node PID, policy_node PID"
        self.node_pids = [int(p) for _ in range(workers)
                          for p in re.findall(r"_node (\d+)", self.script.stdout.readline())]
        os.environ["ROS_DOMAIN_ID"], os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = str(domain), "LOCALHOST"
        self.context = init_context(domain)
        self.inner = RosEvaluator([f"/w{k}" for k in range(workers)], context=self.context, server_timeout=60.0)

    def evaluate(self, jobs):
        return self.inner.evaluate(jobs)

    def cpu_seconds(self) -> float:
        """CPU time so far of the pairs' nodes (user + system, every thread) and of this process (the evaluator)."""
        ticks = os.sysconf("SC_CLK_TCK")
        nodes = 0.0
        for pid in self.node_pids:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            nodes += (int(fields[11]) + int(fields[12])) / ticks
        own = resource.getrusage(resource.RUSAGE_SELF)
        return nodes + own.ru_utime + own.ru_stime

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


WARM_JOBS = 8  # jobs per worker evaluated before the timing, after prepare (caches, first episodes)


def rate(path: str, workers: int, jobs: list[RolloutJob], domain: int, min_seconds: float) -> dict:
    """One measurement: the path at ``workers`` built, warmed, then timed over whole evaluations of ``jobs`` until
    ``min_seconds`` passed; its rate (episodes/s), bytes shipped per episode, the results of its first timed
    evaluation, and (ROS) the cores it used."""
    evaluator = make_path(path, workers, domain)
    try:
        if hasattr(evaluator, "prepare"):  # every scene built in every worker, so no timed chunk builds one
            evaluator.prepare(sorted({j.variant for j in jobs}, key=lambda v: v.parameters))
            evaluator.evaluate(jobs[:WARM_JOBS * workers])
        else:  # Ray, ROS: no prepare, so a whole evaluation builds the scenes (about 40 ms each) before the timing
            evaluator.evaluate(jobs)
        cpu_before = evaluator.cpu_seconds() if path == "ros" else 0.0
        began, episodes, results = time.perf_counter(), 0, None
        while episodes == 0 or time.perf_counter() - began < min_seconds:
            evaluated = evaluator.evaluate(jobs)
            results, episodes = results or evaluated, episodes + len(evaluated)
        wall = time.perf_counter() - began
        cores = (evaluator.cpu_seconds() - cpu_before) / wall if path == "ros" else None
        return {"rate": episodes / wall, "shipped": shipped_bytes(path, results), "results": results, "cores": cores}
    finally:
        evaluator.close()


def cell(path: str, jobs: list[RolloutJob], rounds: int, domain: int, min_seconds: float) -> tuple[list, int]:
    """``rounds`` rounds of 1 then 2 workers (in-process: 1), the order swapped every other round; the
    measurements by round, and the last DDS domain used."""
    counts = (1,) if path == "inprocess" else (1, 2)
    measured = []
    for r in range(rounds):
        by_workers = {}
        for workers in (counts if r % 2 == 0 else counts[::-1]):
            domain += 1
            by_workers[workers] = rate(path, workers, jobs, domain, min_seconds)
        measured.append(by_workers)
    return measured, domain


def row(family: str, path: str, measured: list, reference: list) -> str:
    """The cell's line: median rates, the median of the rounds' scaling and its range, shipped bytes, equal J."""
    one = [m[1]["rate"] for m in measured]
    equal = all([r.cost for r in m["results"]] == reference for by in measured for m in by.values())
    shipped = measured[0][max(measured[0])]["shipped"]
    line = f"{family:7s} {path:16s} {np.median(one):11.1f} "
    if 2 in measured[0]:
        ratios = [m[2]["rate"] / m[1]["rate"] for m in measured]
        line += (f"{np.median([m[2]['rate'] for m in measured]):12.1f} {np.median(ratios):7.2f}x "
                 f"{min(ratios):6.2f}-{max(ratios):.2f}x")
    else:
        line += f"{'-':>12s} {'-':>8s} {'-':>12s}"
    line += f" {shipped:13.0f} {'yes' if equal else 'NO':>8s}"
    if path == "ros":
        line += f"\n{'':7s} {'':16s} one pair uses {np.median([m[1]['cores'] for m in measured]):.2f} cores " \
                f"(its nodes and the evaluator; rounds' median): on 2 cores 2 pairs at the same CPU per episode " \
                f"run {2 / np.median([m[1]['cores'] for m in measured]):.2f}x one pair"
    return line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--jobs", type=int, default=400, help="jobs per family (every path but ROS)")
    parser.add_argument("--ros-jobs", type=int, default=12, help="jobs per family over ROS (lockstep: slow)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of 1 and 2 workers per cell")
    parser.add_argument("--min-seconds", type=float, default=2.0,
                        help="each measurement times whole evaluations of the jobs until this long has passed")
    parser.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES))
    parser.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS))
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, _stop_pairs_and_exit)
    rollout = InProcessRollout()
    print(f"machine: {os.cpu_count()} cores; python {sys.version.split()[0]}; pid {os.getpid()} session "
          f"{os.getsid(0)} group {os.getpgrp()}; stdin {'a tty' if os.isatty(0) else os.readlink('/proc/self/fd/0')}")
    print(f"rounds {args.rounds} per cell, each measurement >= {args.min_seconds:g} s of whole evaluations")
    print(f"{'family':7s} {'path':16s} {'1 worker/s':>11s} {'2 workers/s':>12s} {'scaling':>8s} {'range':>12s} "
          f"{'shipped B/ep':>13s} {'equal J':>8s}", flush=True)
    domain = 90
    for family in args.families:
        base = imitation_policy(source_variants(family)[0], rollout.world, 0)
        jobs_of = {n: family_jobs(family, base, n) for n in {args.jobs, args.ros_jobs}}
        local = InProcessEvaluator(engine="sequential")  # the reference J (a scene per variant: closed after)
        references = {n: [r.cost for r in local.evaluate(jobs)] for n, jobs in jobs_of.items()}
        local.close()
        for path in args.paths:
            count = args.ros_jobs if path == "ros" else args.jobs
            measured, domain = cell(path, jobs_of[count], args.rounds, domain, args.min_seconds)
            print(row(family, path, measured, references[count]), flush=True)
    rollout.close()


if __name__ == "__main__":
    main()
