"""The one evaluator interface the learners use: a batch of rollout jobs in, episode results out.

Learners never know who runs an episode (dmpbbo-style). Implementations return identical
results for identical jobs: :class:`InProcessEvaluator` (a pybullet world in this process),
:class:`ProcessPoolEvaluator` (worlds in worker processes), :class:`tbtl_learner.ray_evaluator.
RayEvaluator` (worlds in Ray actors, on this machine or a cluster), and
:class:`tbtl_learner.ros_evaluator.RosEvaluator` (sim_node + policy_node pairs over DDS, in
lockstep). The last two live in their own modules so that this one, and the learners, import
neither ray nor rclpy.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tbtl_learner.rollout import InProcessRollout
from tbtl_sim.episode import EpisodeResult
from tbtl_sim.physics import PhysicsConfig
from tbtl_sim.tasks import EPISODE_DURATION, TaskVariant


@dataclass(frozen=True)
class RolloutJob:
    """One episode to run: a task variant and the weights W of a policy class (default RBF+PD, 28 x 2)."""

    variant: TaskVariant
    weights: np.ndarray
    seed: int = 0
    policy: str = "rbf_pd"  # tbtl_learner.policy_classes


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

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        return [self.rollout(job.variant, job.weights, job.seed, self.duration, policy=job.policy).result
                for job in jobs]

    def close(self) -> None:
        self.rollout.close()


def _init_worker(config: PhysicsConfig | None, duration: float) -> None:
    global _WORKER_ROLLOUT, _WORKER_DURATION
    _WORKER_ROLLOUT = InProcessRollout(config)
    _WORKER_DURATION = duration


def _run_job(job: RolloutJob) -> EpisodeResult:
    return _WORKER_ROLLOUT(job.variant, job.weights, job.seed, _WORKER_DURATION, policy=job.policy).result


_WORKER_ROLLOUT: InProcessRollout | None = None
_WORKER_DURATION = EPISODE_DURATION


class ProcessPoolEvaluator:
    """Spreads jobs over ``workers`` processes, each with its own pybullet world (numpy threads pinned
    to 1). Results equal the in-process evaluator's: same code, deterministic episodes."""

    def __init__(self, workers: int | None = None, config: PhysicsConfig | None = None,
                 duration: float = EPISODE_DURATION) -> None:
        self.workers = workers or os.cpu_count() or 1
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        context = multiprocessing.get_context("spawn")
        self.pool = context.Pool(self.workers, initializer=_init_worker, initargs=(config, duration))

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        chunk = max(1, len(jobs) // (self.workers * 4))
        return self.pool.map(_run_job, list(jobs), chunksize=chunk)

    def close(self) -> None:
        self.pool.close()
        self.pool.join()


EVALUATORS = ("inprocess", "pool", "ray", "ros")


def make_evaluator(kind: str = "inprocess", workers: int | None = None, **options) -> Evaluator:
    """``inprocess`` (one process), ``pool`` (processes on this machine), ``ray`` (Ray actors, local or
    on a cluster: ``address=``), or ``ros`` (sim+policy pairs over DDS: ``namespace=`` one or a list)."""
    if kind == "inprocess":
        return InProcessEvaluator(**options)
    if kind == "pool":
        return ProcessPoolEvaluator(workers, **options)
    if kind == "ray":
        from tbtl_learner.ray_evaluator import RayEvaluator  # the only module that imports ray

        return RayEvaluator(workers, **options)
    if kind == "ros":
        from tbtl_learner.ros_evaluator import RosEvaluator  # the only evaluator that needs rclpy

        return RosEvaluator(**options)
    raise ValueError(f"unknown evaluator {kind!r}; expected one of {', '.join(EVALUATORS)}")
