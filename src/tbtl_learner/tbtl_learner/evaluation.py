"""The one evaluator interface the learners use: a batch of rollout jobs in, episode results out.

Learners never know who runs an episode (dmpbbo-style). Implementations return identical
results for identical jobs: :class:`InProcessEvaluator` (a pybullet world in this process) and
:class:`RosEvaluator` (a sim_node + policy_node pair over DDS, in lockstep).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from rclpy.context import Context

from tbtl_learner.commander import EpisodeCommander
from tbtl_learner.rollout import InProcessRollout
from tbtl_sim.episode import EpisodeResult
from tbtl_sim.physics import PhysicsConfig
from tbtl_sim.tasks import EPISODE_DURATION, TaskVariant


@dataclass(frozen=True)
class RolloutJob:
    """One episode to run: a task variant and the policy weights W (28 x 2)."""

    variant: TaskVariant
    weights: np.ndarray
    seed: int = 0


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
        return [self.rollout(job.variant, job.weights, job.seed, self.duration).result for job in jobs]

    def close(self) -> None:
        self.rollout.close()


class RosEvaluator:
    """Runs jobs over ROS on one sim+policy pair under ``namespace`` (lockstep sim node)."""

    def __init__(self, namespace: str = "/tbtl", context: Context | None = None,
                 config: PhysicsConfig | None = None, duration: float = EPISODE_DURATION,
                 server_timeout: float = 20.0) -> None:
        period = (config or PhysicsConfig()).control_period
        self.commander = EpisodeCommander(namespace, context=context, control_period=period)
        self.commander.wait_for_servers(server_timeout)
        self.duration = duration

    def evaluate(self, jobs: Sequence[RolloutJob]) -> list[EpisodeResult]:
        return [self.commander.run(job.variant, job.weights, job.seed, self.duration) for job in jobs]

    def close(self) -> None:
        self.commander.close()
