"""The one evaluator interface the learners use: a batch of rollout jobs in, episode results out.

Learners never know who runs an episode (dmpbbo-style). Implementations return identical
results for identical jobs: :class:`InProcessEvaluator` (a pybullet world in this process) and
:class:`ProcessPoolEvaluator` (worlds in worker processes) here;
:class:`tbtl_learner.engines.ray_evaluator.RayEvaluator` (Ray actors, on this machine or a
cluster) and :class:`tbtl_learner.ros.ros_evaluator.RosEvaluator` (sim_node + policy_node pairs
over DDS, in lockstep) above the core. This module knows none of them: the factory that knows
every adapter is :func:`tbtl_learner.core.evaluators.make_evaluator`.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tbtl_learner.core.rollout import BATCH_SIZE, BatchedRollout, InProcessRollout
from tbtl_sim.core.episode import EpisodeResult
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION, TaskVariant


@dataclass(frozen=True)
class RolloutJob:
    """One episode to run: a task variant and the weights W of a policy class (default RBF+PD, 28 x 2)."""

    variant: TaskVariant
    weights: np.ndarray
    policy: str = "rbf_pd"  # tbtl_learner.core.policy_classes
    # False: a catch family's ball may leave the simulation at t_m (the same J and success; in_cup_at_end and
    # end_distance unknown, ``ball_to_end`` False) where the engine can do it (the sequential one)
    to_end: bool = True


EVALUATOR_KINDS = ("inprocess", "pool", "ray", "ros")  # what tbtl_learner.core.evaluators.make_evaluator builds


class Evaluator(Protocol):
    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        """Run every job; results in the order of the jobs."""

    def close(self) -> None:
        """Release worlds, processes or connections."""

    def interrupt(self) -> None:
        """From another thread: end the rollouts being waited for at once (the batch is then incomplete and
        ``evaluate`` raises); an evaluator whose rollouts run to the end of their batch does nothing."""


# sequential: one episode at a time (the reference, and the faster engine where learners' runs were timed: at
# study scale reach ran 2.0x faster on it than batched since its float loop, throw 1.09-1.15x; ball-in-cup and
# casting episodes 1.5x and 1.3x in-process; docs/journal.md, "reach on the sequential engine") | batched: many
# episodes of a family in one world (the same bits on reach and throw; on ball-in-cup and casting a shared world
# changes the last bits of learned catches' contacts)
ENGINES = ("sequential", "batched")
DEFAULT_ENGINE = "sequential"


def check_engine(engine: str) -> str:
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")
    return engine


class JobRunner:
    """Runs jobs in this process with ``engine``: ``sequential`` (one pybullet world, one episode at a time) or
    ``batched`` (``tbtl_learner.core.rollout.BatchedRollout`` for the policy classes that have a batch
    controller, the others sequentially)."""

    def __init__(self, config: PhysicsConfig | None = None, duration: float = EPISODE_DURATION,
                 engine: str = DEFAULT_ENGINE, batch_size: int = BATCH_SIZE) -> None:
        self.engine, self.duration = check_engine(engine), duration
        self.rollout = InProcessRollout(config)
        self.batched = BatchedRollout(config, batch_size) if engine == "batched" else None

    def _batches(self, job: RolloutJob) -> bool:
        return self.batched is not None and self.batched.supports(job.policy)

    def run(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        results: list[EpisodeResult | None] = [None] * len(jobs)
        batches: dict[str, list[int]] = {}
        for i, job in enumerate(jobs):
            if self._batches(job):
                batches.setdefault(job.policy, []).append(i)
            else:
                results[i] = self.rollout(job.variant, job.weights, duration=self.duration, policy=job.policy,
                                          stop_ball_at_catch=not job.to_end).result
        for policy, indices in batches.items():
            episodes = self.batched([jobs[i].variant for i in indices], [jobs[i].weights for i in indices],
                                    self.duration, policy)
            for i, episode in zip(indices, episodes):
                results[i] = episode.result
        return results

    def prepare(self, variants: Sequence[TaskVariant]) -> int:
        """Build the sequential world's scene of each variant now (a scene is built on its first episode, about
        40 ms for a ball scene; later episodes restore it); the count of scenes built."""
        for variant in variants:
            self.rollout.world.reset(variant.scene())
        return self.rollout.world.built_scenes

    def close(self) -> None:
        self.rollout.close()
        if self.batched is not None:
            self.batched.close()


class InProcessEvaluator:
    """Runs jobs in this process (``engine``: see :class:`JobRunner`)."""

    def __init__(self, config: PhysicsConfig | None = None, duration: float = EPISODE_DURATION,
                 engine: str = DEFAULT_ENGINE, batch_size: int = BATCH_SIZE) -> None:
        self.runner = JobRunner(config, duration, engine, batch_size)

    @property
    def description(self) -> str:
        return f"in-process evaluator (1 process, {self.runner.engine} engine)"

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        return self.runner.run(jobs)

    def prepare(self, variants: Sequence[TaskVariant]) -> dict[int, int]:
        """Build every variant's scene now; {this process's pid: scenes it holds}."""
        return {os.getpid(): self.runner.prepare(variants)}

    def interrupt(self) -> None:
        """Nothing: the batch runs to its end in this process (a generation lasts seconds)."""

    def close(self) -> None:
        self.runner.close()


def _init_worker(parent: int, barrier, config: PhysicsConfig | None, duration: float, engine: str,
                 batch_size: int) -> None:
    global _WORKER_RUNNER, _WORKER_BARRIER
    _WORKER_BARRIER = barrier
    # Ctrl-C reaches the whole process group: the parent alone takes it and stops the workers (close), which
    # would otherwise each print a KeyboardInterrupt's traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_without, args=(parent,), name="exit-without-parent", daemon=True).start()
    _WORKER_RUNNER = JobRunner(config, duration, engine, batch_size)


PARENT_CHECK_PERIOD = 0.5  # s between a pool worker's checks that its parent still runs


def _exit_without(parent: int) -> None:
    """In a pool worker: end this process as soon as the pool's process ``parent`` is gone (killed, by any
    signal, SIGKILL too). Without it an orphaned worker ran on to the end of its whole run, minutes at full CPU."""
    while os.getppid() == parent:
        time.sleep(PARENT_CHECK_PERIOD)
    os._exit(1)


def _run_jobs(jobs: list[RolloutJob]) -> list[EpisodeResult]:
    return _WORKER_RUNNER.run(jobs)


def _prepare_worker(variants: list[TaskVariant]) -> tuple[int, int]:
    """In a worker: build the scenes, then wait for every other worker at the barrier (so each of the pool's
    prepare tasks runs in a worker of its own); (this worker's pid, the scenes it holds)."""
    count = _WORKER_RUNNER.prepare(variants)
    _WORKER_BARRIER.wait()
    return os.getpid(), count


class _WorkerEvaluator:
    """A pool worker's own world as the evaluator of a whole run in that worker (``ProcessPoolEvaluator.map_runs``)."""

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        return _WORKER_RUNNER.run(jobs)

    def interrupt(self) -> None:
        """Nothing: the batch runs to its end in this worker."""

    def close(self) -> None:
        """Nothing: the world is the worker's."""


def _run_whole(call: tuple) -> tuple:
    """In a worker: ``function(evaluator, *args)`` with this worker's world as the evaluator; (index, its result)."""
    index, function, args = call
    return index, function(_WorkerEvaluator(), *args)


_WORKER_RUNNER: JobRunner | None = None
_WORKER_BARRIER = None  # the pool's barrier: one prepare task per worker


WORKER_THREAD_LIMITS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextlib.contextmanager
def _environment(defaults: dict[str, str]):
    """``os.environ`` with ``defaults`` for the variables it lacks, restored on exit."""
    added = {k: v for k, v in defaults.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


class ProcessPoolEvaluator:
    """Spreads jobs over ``workers`` processes, each with its own pybullet world (numpy threads pinned
    to 1). Results equal the in-process evaluator's: same code, deterministic episodes."""

    def __init__(self, workers: int | None = None, config: PhysicsConfig | None = None,
                 duration: float = EPISODE_DURATION, engine: str = DEFAULT_ENGINE, batch_size: int = BATCH_SIZE) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.engine = check_engine(engine)
        context = multiprocessing.get_context("spawn")
        # The workers must see the thread limits before they import numpy, i.e. in the environment
        # they are spawned with; the parent's environment is restored at once.
        with _environment(WORKER_THREAD_LIMITS):
            self.pool = context.Pool(self.workers, initializer=_init_worker, initargs=(
                os.getpid(), context.Barrier(self.workers), config, duration, engine, batch_size))

    @property
    def description(self) -> str:
        return f"process pool ({self.workers} workers, {self.engine} engine)"

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        """Contiguous chunks of the jobs, 4 per worker (sequential) or 2 (batched: chunks hold whole batches)."""
        jobs = list(jobs)
        pieces = self.workers * (4 if self.engine == "sequential" else 2)
        size = max(1, -(-len(jobs) // pieces))
        chunks = [jobs[i:i + size] for i in range(0, len(jobs), size)]
        return [result for chunk in self.pool.map(_run_jobs, chunks, chunksize=1) for result in chunk]

    def prepare(self, variants: Sequence[TaskVariant]) -> dict[int, int]:
        """Build every variant's scene in every worker now; {worker pid: scenes it holds}. A worker builds a
        scene on the first episode of it that it runs (about 40 ms for a ball scene, four times a restored one's
        episode), and the pool hands each chunk to whichever worker is free, so until every worker has met every
        variant a generation's time depends on which worker drew which chunk."""
        return dict(self.pool.map(_prepare_worker, [list(variants)] * self.workers, chunksize=1))

    def map_runs(self, function, calls: Sequence[tuple]):
        """Independent whole runs, one per worker at a time: ``function(evaluator, *args)`` for each ``args`` in
        ``calls``, run in a worker with that worker's world as ``evaluator`` (``function`` must be importable:
        a module's top-level function); yields ``(index in calls, result)`` as the runs finish. The results are
        those of running each call in one process (same code, deterministic episodes); with no barrier per
        generation and no rollouts shipped, a study's runs went 1.10x and 1.17x faster on 2 workers
        (``scripts/bench_study_runs.py``; docs/journal.md, "Benchmarks")."""
        self._runs_in_flight = True
        yield from self.pool.imap_unordered(_run_whole, [(i, function, args) for i, args in enumerate(calls)])
        self._runs_in_flight = False

    def interrupt(self) -> None:
        """Nothing: the batch runs to its end in the workers (a generation lasts seconds)."""

    def close(self) -> None:
        """Wait for the workers; stop them at once if runs of ``map_runs`` are still queued (an interrupted study)."""
        if getattr(self, "_runs_in_flight", False):
            self.pool.terminate()
        else:
            self.pool.close()
        self.pool.join()
