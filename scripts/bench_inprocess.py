#!/usr/bin/env python3
"""Benchmark of in-process rollouts, measured side by side in one run (the machines are noisy).

1. Episodes per second on one core per family (5 s episodes, 240 Hz physics, 120 Hz control,
   each family's imitation policy on a source variant), next to the raw-physics bound: the same
   world reset the same way and stepped as often with no Python work per step (only
   ``stepSimulation``), and the step+read bound: the same plus the two calls per step that read
   the ball's state back (what any string model driven from Python needs). Ratio = rate / bound.
2. The batched engine (``tbtl_sim.core.batch``): episodes/s per family and batch size B, next to the
   sequential rate of the same episodes (each family's imitation policy on B distinct source variants).
3. The ball stopped at t_m (``stop_ball_at_catch``, what learners without keep_in ask for): episodes/s of the
   sequential engine with and without it on the same jobs (the family's imitation policies perturbed, on distinct
   target variants: catches, misses and balls that never come down, as in learning), and how many of those
   jobs end with the same cost and success (all must).
4. The float loop (``ArmWorld.track``: a PD tracking law's ticks in Python floats, the ball's pybullet substeps in
   them while it flies, the end-effector alone after t_m and on reach): episodes/s of the same jobs stepped tick by
   tick and in the float loop, and how many are identical (all must).
5. What learners get, against the issue's baseline: the same perturbed jobs run as every rollout ran when issue 13
   was filed (the ball to the end, the end-effector stepped tick by tick, one episode at a time) and as the
   learners' evaluators run them now (``RolloutJob(to_end=False)`` on the in-process evaluator's default
   ``sequential`` engine: the ball stopped at t_m, the float loop), with how many end with
   the same cost and success (all must), against the issue's goals (ball-in-cup >= 5x, every family >= 4x).
   That baseline runs on today's code, so it shares every speed-up of the physics and the plan since: a lower bound.
   With ``--baseline-tree DIR`` (a checkout of bdef7a8, the last commit before issue 13's first change: ``git worktree add DIR
   bdef7a8``) the same jobs also run on that code (``scripts/baseline_rollouts.py`` in a subprocess), in turn.
6. Scaling of the process-pool evaluator with 1 and 2 workers on the same batch of ball-in-cup
   jobs (distinct variants, so scene caching is exercised as in learning), sequential and batched.
7. With ``--equivalence N``: batched vs sequential on N random RBF+PD policies per family and on the
   golden episodes: success agreement, the share of equal costs, and the cost differences.

Run: ``. scripts/setup.sh && python scripts/bench_inprocess.py [--episodes N] [--batch M] [--sizes B ...]
[--equivalence N] [--baseline-tree DIR] [--sections 1 ... 6]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.evaluation import InProcessEvaluator, ProcessPoolEvaluator, RolloutJob
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.rollout import BatchedRollout, InProcessRollout
from tbtl_policy.core.network import RbfPdPolicy
from tbtl_sim.core.episode import TickByTick, run_episode
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import sample_variants, source_variants, target_variants

GOLDEN = Path(__file__).resolve().parents[1] / "src" / "tbtl_learner" / "test" / "data" / "golden_episodes.json"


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


def batched_rate(family: str, weights: np.ndarray, size: int, episodes: int) -> tuple[float, float]:
    """(batched, sequential) episodes/s on ``episodes`` episodes of ``size`` distinct source variants."""
    variants = [source_variants(family)[i % 16] for i in range(episodes)]
    batched, sequential = BatchedRollout(batch_size=size), InProcessRollout()
    try:
        batched(variants[:size], [weights] * size)  # worlds built
        start = time.perf_counter()
        batched(variants, [weights] * episodes)
        fast = episodes / (time.perf_counter() - start)
        for v in set(variants):
            sequential(v, weights)  # scenes built
        start = time.perf_counter()
        for v in variants:
            sequential(v, weights)
        return fast, episodes / (time.perf_counter() - start)
    finally:
        batched.close()
        sequential.close()


def equivalence(count: int) -> None:
    """Batched vs sequential on ``count`` random RBF+PD policies per family, and on the golden episodes."""
    pc = policy_class("rbf_pd")
    sequential, batched = InProcessRollout(), BatchedRollout()
    print(f"equivalence, {count} random RBF+PD policies per family (W0 + row_scales N(0, 1), repaired):")
    print(f"{'family':8s} {'success agree':>14s} {'successes seq/bat':>18s} {'cost equal (1e-9)':>18s} "
          f"{'|dJ| p50':>9s} {'p99':>9s} {'max':>9s}")
    for k, family in enumerate(FAMILIES):
        rng = np.random.default_rng(1000 + k)
        variants = sample_variants(family, count, seed=2000 + k)
        weights = [pc.repair(pc.default + pc.row_scales * rng.normal(0.0, 1.0, pc.shape))[0] for _ in range(count)]
        a = [sequential(v, w).result for v, w in zip(variants, weights)]
        b = [e.result for e in batched(variants, weights)]
        d = np.array([abs(x.cost - y.cost) for x, y in zip(a, b)])
        equal = np.mean(d <= 1e-9 * np.maximum(1.0, np.abs([x.cost for x in a])))
        print(f"{family:8s} {np.mean([x.success == y.success for x, y in zip(a, b)]):14.3f} "
              f"{sum(x.success for x in a):>8d}/{sum(y.success for y in b):<9d} {equal:18.3f} "
              f"{np.percentile(d, 50):9.2e} {np.percentile(d, 99):9.2e} {d.max():9.2e}", flush=True)
    golden = json.loads(GOLDEN.read_text())
    pairs = [(source_variants(g["family"])[g["source_index"]], np.array(g["weights"])) for g in golden]
    a = [sequential(v, w).result for v, w in pairs]
    b = [e.result for e in batched([v for v, _ in pairs], [w for _, w in pairs])]
    agree = [x.success == y.success for x, y in zip(a, b)]
    print(f"golden episodes: {sum(agree)}/{len(pairs)} agree on success "
          f"({sum(x.success for x in a)} successes sequential, {sum(y.success for y in b)} batched); "
          f"{sum(abs(x.cost - y.cost) <= 1e-9 * max(1.0, abs(x.cost)) for x, y in zip(a, b))} equal costs")
    sequential.close()
    batched.close()


def perturbed_jobs(family: str, base: np.ndarray, count: int) -> list[tuple]:
    """``count`` (target variant, W): perturbations of ``base`` (a third at 0.1, the rest at 0.5 search units)."""
    pc = policy_class("rbf_pd")
    rng = np.random.default_rng(1)
    variants = target_variants(family)
    return [(variants[i % len(variants)], pc.repair(base + pc.row_scales * rng.normal(0, 0.1 if i % 3 == 0 else 0.5,
                                                                                      pc.shape))[0])
            for i in range(count)]


def stop_ball_rates(rollout: InProcessRollout, family: str, base: np.ndarray, count: int) -> tuple[float, float, int, float]:
    """(episodes/s to the end, episodes/s with the ball stopped at t_m, jobs with equal cost and success, share of
    them stopped) on ``count`` perturbed jobs (:func:`perturbed_jobs`)."""
    jobs = perturbed_jobs(family, base, count)
    for v, w in jobs[:4]:
        rollout(v, w)  # builds the scenes
    start = time.perf_counter()
    full = [rollout(v, w).result for v, w in jobs]
    middle = time.perf_counter()
    stopped = [rollout(v, w, stop_ball_at_catch=True).result for v, w in jobs]
    end = time.perf_counter()
    equal = sum(a.cost == b.cost and a.success == b.success for a, b in zip(full, stopped))
    return count / (middle - start), count / (end - middle), equal, float(np.mean([not r.ball_to_end for r in stopped]))


def float_loop_rates(rollout: InProcessRollout, family: str, base: np.ndarray, count: int) -> tuple[float, float, int]:
    """(episodes/s stepped tick by tick, episodes/s in ArmWorld.track's float loop, episodes identical in result and
    trajectory) on ``count`` perturbed jobs, balls stopped at t_m."""
    jobs = perturbed_jobs(family, base, count)
    dt = rollout.control_period

    def run(wrap) -> tuple[float, list]:
        start = time.perf_counter()
        episodes = [run_episode(rollout.world, v, wrap(RbfPdPolicy(w, dt)), stop_ball_at_catch=True) for v, w in jobs]
        return count / (time.perf_counter() - start), episodes

    run(lambda c: c)  # builds the scenes
    slow, reference = run(TickByTick)
    fast, episodes = run(lambda c: c)
    same = sum(str(a.result) == str(b.result) and all(
        np.array_equal(x, y, equal_nan=True) for x, y in zip(dataclasses.astuple(a.trajectory),
                                                              dataclasses.astuple(b.trajectory)))
        for a, b in zip(reference, episodes))
    return slow, fast, same


def baseline_rates(rollout: InProcessRollout, family: str, base: np.ndarray, count: int, tree: Path | None = None,
                   rounds: int = 3) -> tuple[float, float | None, float, int, int | None]:
    """On ``count`` perturbed jobs (:func:`perturbed_jobs`): (episodes/s the way every rollout ran when issue 13 was
    filed, on today's code: ball to the end, tick by tick; the same on the code of checkout ``tree`` in a
    subprocess, ``scripts/baseline_rollouts.py``, or None; episodes/s as the learners' in-process evaluator runs them
    now; jobs with equal cost and success today, and on ``tree``). The ways run in turn ``rounds`` times, so that a
    slower spell of the machine falls on all of them."""
    jobs = perturbed_jobs(family, base, count)
    learners_jobs = [RolloutJob(v, w, to_end=False) for v, w in jobs]
    dt = rollout.control_period
    evaluator = InProcessEvaluator()
    spent = [0.0, 0.0, 0.0]
    with tempfile.TemporaryDirectory() as folder:
        jobs_path, out_path = Path(folder) / "jobs.npz", Path(folder) / "out.npz"
        save_jobs(jobs_path, family, jobs)
        try:
            evaluator.evaluate(learners_jobs)  # builds its world's scenes (the baseline's world built them above)
            for _ in range(rounds):
                start = time.perf_counter()
                then = [run_episode(rollout.world, v, TickByTick(RbfPdPolicy(w, dt))).result for v, w in jobs]
                spent[0] += time.perf_counter() - start
                if tree is not None:
                    spent[1] += run_on_tree(tree, jobs_path, out_path)
                start = time.perf_counter()
                now = evaluator.evaluate(learners_jobs)
                spent[2] += time.perf_counter() - start
        finally:
            evaluator.close()
        equal = sum(a.cost == b.cost and a.success == b.success for a, b in zip(then, now))
        equal_tree = None
        if tree is not None:
            out = np.load(out_path)
            equal_tree = sum(c == r.cost and bool(s) == r.success for c, s, r in zip(out["cost"], out["success"], now))
    rate = [rounds * count / t if t else None for t in spent]
    return rate[0], rate[1], rate[2], equal, equal_tree


def save_jobs(path: Path, family: str, jobs: list[tuple]) -> None:
    """``(variant, W)`` jobs of one family as ``scripts/baseline_rollouts.py`` reads them."""
    np.savez(path, family=family, parameters=np.array([v.parameters for v, _ in jobs]), weights=np.array([w for _, w in jobs]))


def run_on_tree(tree: Path, jobs_path: Path, out_path: Path) -> float:
    """``scripts/baseline_rollouts.py`` on the tbtl packages of checkout ``tree``: the seconds its timed pass took."""
    packages = [str(tree / "src" / name) for name in ("tbtl_sim", "tbtl_policy", "tbtl_learner")]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([*packages, os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, str(Path(__file__).with_name("baseline_rollouts.py")), str(jobs_path),
                           str(out_path)], env=env, capture_output=True, text=True, check=True)
    return float(done.stdout.split()[-1])


def pool_rate(workers: int, jobs: list[RolloutJob], engine: str = "sequential") -> float:
    evaluator = ProcessPoolEvaluator(workers, engine=engine)
    try:
        evaluator.prepare(sorted({j.variant for j in jobs}, key=lambda v: v.parameters))  # every scene, every worker
        evaluator.evaluate(jobs)  # workers warm
        start = time.perf_counter()
        evaluator.evaluate(jobs)
        return len(jobs) / (time.perf_counter() - start)
    finally:
        evaluator.close()


def section_rates(rollout: InProcessRollout, weights_by_family: dict, episodes: int) -> None:
    """1. Episodes/s per family next to the raw-physics and step+read bounds."""
    print(f"{'family':8s} {'episodes/s':>11s} {'raw bound/s':>12s} {'ratio':>6s} {'step+read bound/s':>18s} {'ratio':>6s}")
    for family, weights in weights_by_family.items():
        variant = source_variants(family)[0]
        rate = rollout_rate(rollout, variant, weights, episodes)
        bound = raw_physics_rate(rollout, variant, episodes)
        read_bound = raw_physics_rate(rollout, variant, episodes, read_ball=family != "reach")
        print(f"{family:8s} {rate:11.1f} {bound:12.1f} {rate / bound:6.2f} {read_bound:18.1f} {rate / read_bound:6.2f}",
              flush=True)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of this process: {rss:.0f} MiB")


def section_batched(weights_by_family: dict, batch: int, sizes: list[int]) -> None:
    """2. The batched engine against the sequential one, per family and batch size."""
    print(f"batched engine, {batch // 4} episodes per family and batch size (same run, distinct variants):")
    print(f"{'family':8s} {'B':>4s} {'batched/s':>10s} {'sequential/s':>13s} {'speed-up':>9s}")
    for family, weights in weights_by_family.items():
        for size in sizes:
            fast, slow = batched_rate(family, weights, size, max(size, batch // 4))
            print(f"{family:8s} {size:4d} {fast:10.1f} {slow:13.1f} {fast / slow:8.2f}x", flush=True)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of this process after the batch worlds: {rss:.0f} MiB")


def section_stopped(rollout: InProcessRollout, weights_by_family: dict, count: int) -> None:
    """3. The ball stopped at t_m against the ball to the end."""
    print(f"the ball stopped at t_m (sequential engine, {count} perturbed imitation policies per catch family, "
          "on the 50 target variants: their scenes raise the peak memory after this):")
    print(f"{'family':8s} {'to the end/s':>13s} {'stopped/s':>10s} {'speed-up':>9s} {'equal J':>8s} {'stopped':>8s}")
    for family, weights in weights_by_family.items():
        if family == "reach":
            continue
        full, stopped, equal, share = stop_ball_rates(rollout, family, weights, count)
        print(f"{family:8s} {full:13.1f} {stopped:10.1f} {stopped / full:8.2f}x {equal:4d}/{count:<3d} {share:8.0%}",
              flush=True)


def section_float_loop(rollout: InProcessRollout, weights_by_family: dict, count: int) -> None:
    """4. The float loop against tick by tick."""
    print(f"the float loop (ArmWorld.track: the PD law in floats, the ball's substeps in it while it flies; the same "
          f"{count} perturbed jobs per family, balls stopped at t_m, against the same episodes stepped tick by tick):")
    print(f"{'family':8s} {'tick by tick/s':>15s} {'float loop/s':>13s} {'speed-up':>9s} {'identical':>10s}")
    for family, weights in weights_by_family.items():
        slow, fast, same = float_loop_rates(rollout, family, weights, count)
        print(f"{family:8s} {slow:15.1f} {fast:13.1f} {fast / slow:8.2f}x {same:5d}/{count:<3d}", flush=True)


def section_baseline(rollout: InProcessRollout, weights_by_family: dict, count: int, tree: Path | None) -> None:
    """5. What learners get, against issue 13's baseline (emulated on today's code, and on ``tree``'s code)."""
    print(f"what learners get, against issue 13's baseline (the same {count} perturbed jobs per family: ball to the "
          "end and tick by tick, one at a time, as when the issue was filed, on today's code"
          + (f" and on the code of {tree}" if tree else "") + "; RolloutJob(to_end=False) on the in-process evaluator's "
          "default engine, as learners run them now; the ways in turn, 3 times):")
    print(f"{'family':8s} {'baseline/s':>11s} {'now/s':>8s} {'speed-up':>9s} {'goal':>5s} {'equal J':>8s}"
          + (f" {'issue code/s':>13s} {'speed-up':>9s} {'equal J':>8s}" if tree else ""))
    for family, weights in weights_by_family.items():
        then, then_tree, now, equal, equal_tree = baseline_rates(rollout, family, weights, count, tree)
        goal = 5 if family == "bic" else 4
        line = f"{family:8s} {then:11.1f} {now:8.1f} {now / then:8.2f}x {goal:4d}x {equal:4d}/{count:<3d}"
        if tree:
            line += f" {then_tree:13.1f} {now / then_tree:8.2f}x {equal_tree:4d}/{count:<3d}"
        print(line, flush=True)


def section_pool(base: np.ndarray, batch: int) -> None:
    """6. Process-pool scaling on 1 and 2 workers, ball-in-cup."""
    rng = np.random.default_rng(0)
    variants = target_variants("bic")
    jobs = [
        RolloutJob(variants[i % len(variants)], base + np.vstack([rng.normal(0, 0.01, (26, 2)), np.zeros((2, 2))]))
        for i in range(batch)
    ]
    for engine in ("sequential", "batched"):
        one = pool_rate(1, jobs, engine)
        two = pool_rate(2, jobs, engine)
        print(f"process pool, {engine} engine, ball-in-cup, {batch} jobs: 1 worker {one:.1f} episodes/s, "
              f"2 workers {two:.1f} episodes/s, scaling {two / one:.2f}x", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=40, help="episodes per family and measurement")
    parser.add_argument("--batch", type=int, default=400, help="ball-in-cup jobs for the scaling measurement")
    parser.add_argument("--sizes", type=int, nargs="+", default=[8, 16, 30], help="batch sizes B to measure (at most 30)")
    parser.add_argument("--equivalence", type=int, default=0, help="random policies per family for the "
                        "batched-vs-sequential agreement (0 = skip)")
    parser.add_argument("--baseline-tree", type=Path, default=None,
                        help="a checkout of bdef7a8, the last commit before issue 13's first change (git worktree add "
                        "DIR bdef7a8): section 5 also runs its rollouts on that code, in a subprocess")
    parser.add_argument("--sections", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6], choices=range(1, 7),
                        help="which of sections 1-6 to run (default all; section 7 is --equivalence)")
    args = parser.parse_args()
    if args.baseline_tree is not None and not (args.baseline_tree / "src" / "tbtl_sim").is_dir():
        parser.error(f"--baseline-tree {args.baseline_tree} is not a tbtl checkout (no src/tbtl_sim)")
    rollout = InProcessRollout()
    print(f"machine: {os.cpu_count()} cores; 5 s episodes, 240 Hz physics, 120 Hz control")
    weights_by_family = {family: imitation_policy(source_variants(family)[0], rollout.world, 0) for family in FAMILIES}
    count = max(args.episodes, 30) * 3
    sections = {
        1: lambda: section_rates(rollout, weights_by_family, args.episodes),
        2: lambda: section_batched(weights_by_family, args.batch, args.sizes),
        3: lambda: section_stopped(rollout, weights_by_family, count),
        4: lambda: section_float_loop(rollout, weights_by_family, count),
        5: lambda: section_baseline(rollout, weights_by_family, count, args.baseline_tree),
        6: lambda: section_pool(weights_by_family["bic"], args.batch),
    }
    for number in sorted(set(args.sections)):
        sections[number]()
    rollout.close()
    if args.equivalence:
        equivalence(args.equivalence)


if __name__ == "__main__":
    main()
