"""The one evaluator interface the learners use: a batch of rollout jobs in, episode results out.

Learners never know who runs an episode (dmpbbo-style). Implementations return identical
results for identical jobs: :class:`InProcessEvaluator` (a pybullet world in this process) and
:class:`ProcessPoolEvaluator` (worlds in worker processes) here;
:class:`tbtl_learner.engines.ray_evaluator.RayEvaluator` (Ray actors, on this machine or a
cluster) and :class:`tbtl_learner.ros.ros_evaluator.RosEvaluator` (sim_node + policy_node pairs
over DDS, in lockstep) above the core. This module knows none of them: the factory that knows
every adapter is :func:`tbtl_learner.ros.evaluators.make_evaluator`.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.episode import EpisodeResult
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION, TaskVariant


@dataclass(frozen=True)
class RolloutJob:
    """One episode to run: a task variant and the weights W of a policy class (default RBF+PD, 28 x 2)."""

    variant: TaskVariant
    weights: np.ndarray
    policy: str = "rbf_pd"  # tbtl_learner.core.policy_classes


EVALUATOR_KINDS = ("inprocess", "pool", "ray", "ros")  # what tbtl_learner.ros.evaluators.make_evaluator builds


class Evaluator(Protocol):
    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        """Run every job; results in the order of the jobs."""

    def close(self) -> None:
        """Release worlds, processes or connections."""


class InProcessEvaluator:
    """Runs jobs one after another in a pybullet world of this process."""

    def __init__(self, config: PhysicsConfig | None = None, duration: float = EPISODE_DURATION) -> None:
        self.rollout = InProcessRollout(config)
        self.duration = duration

    @property
    def description(self) -> str:
        return "in-process evaluator (1 process)"

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        return [self.rollout(job.variant, job.weights, duration=self.duration, policy=job.policy).result
                for job in jobs]

    def close(self) -> None:
        self.rollout.close()


def _init_worker(config: PhysicsConfig | None, duration: float) -> None:
    global _WORKER_ROLLOUT, _WORKER_DURATION
    _WORKER_ROLLOUT = InProcessRollout(config)
    _WORKER_DURATION = duration


def _run_job(job: RolloutJob) -> EpisodeResult:
    return _WORKER_ROLLOUT(job.variant, job.weights, duration=_WORKER_DURATION, policy=job.policy).result


_WORKER_ROLLOUT: InProcessRollout | None = None
_WORKER_DURATION = EPISODE_DURATION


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
                 duration: float = EPISODE_DURATION) -> None:
        self.workers = workers or os.cpu_count() or 1
        context = multiprocessing.get_context("spawn")
        # The workers must see the thread limits before they import numpy, i.e. in the environment
        # they are spawned with; the parent's environment is restored at once.
        with _environment(WORKER_THREAD_LIMITS):
            self.pool = context.Pool(self.workers, initializer=_init_worker, initargs=(config, duration))

    @property
    def description(self) -> str:
        return f"process pool ({self.workers} workers)"

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        chunk = max(1, len(jobs) // (self.workers * 4))
        return self.pool.map(_run_job, list(jobs), chunksize=chunk)

    def close(self) -> None:
        self.pool.close()
        self.pool.join()
