"""In-process rollouts: (task variant, W, policy class) -> Episode (result + trajectory). Deterministic.

:class:`InProcessRollout` runs one episode at a time (the sequential engine, the reference);
:class:`BatchedRollout` runs many of one family together (``tbtl_sim.core.batch``) for the policy
classes that have a batch controller (RBF+PD).
"""

from __future__ import annotations

import numpy as np

from tbtl_learner.core.policy_classes import policy_class
from tbtl_sim.core.batch import BatchWorld, run_batch
from tbtl_sim.core.episode import Episode, run_episode
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION, TaskVariant
from tbtl_sim.core.worlds import make_world


class InProcessRollout:
    """Runs episodes of a policy class (default the RBF+PD network) in one pybullet world owned by this object."""

    def __init__(self, config: PhysicsConfig | None = None) -> None:
        self.world = make_world(config)

    @property
    def control_period(self) -> float:
        return self.world.config.control_period

    def __call__(
        self,
        variant: TaskVariant,
        weights: np.ndarray,
        seed: int = 0,
        duration: float = EPISODE_DURATION,
        observation_noise: float = 0.0,
        policy: str = "rbf_pd",
        stop_ball_at_catch: bool = False,
    ) -> Episode:
        """One episode of ``variant`` under the policy with weights ``weights`` (RBF+PD: 28 x 2; other
        classes of :mod:`tbtl_learner.core.policy_classes` by name); ``stop_ball_at_catch``: see ``run_episode``."""
        controller = policy_class(policy).make_controller(weights, self.control_period)
        return run_episode(self.world, variant, controller, duration, seed, observation_noise, stop_ball_at_catch)

    def close(self) -> None:
        self.world.close()


BATCH_SIZE = 30  # lanes per batch world (tbtl_sim.core.batch.MAX_LANES)


class BatchedRollout:
    """Runs a list of (variant, W) of one policy class in batch worlds of ``batch_size`` lanes, one world per
    family (built on first use). Each episode's result does not depend on the batch size or on its batch
    mates (tested)."""

    def __init__(self, config: PhysicsConfig | None = None, batch_size: int = BATCH_SIZE) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.config = config or PhysicsConfig()
        self.batch_size = int(batch_size)
        self.worlds: dict[str, BatchWorld] = {}

    @staticmethod
    def supports(policy: str) -> bool:
        return policy_class(policy).batch_controller is not None

    def __call__(self, variants: list[TaskVariant], weights: list[np.ndarray], duration: float = EPISODE_DURATION,
                 policy: str = "rbf_pd") -> list[Episode]:
        """Episodes in the order given; variants of several families are grouped by family."""
        pc = policy_class(policy)
        if pc.batch_controller is None:
            raise ValueError(f"policy class {policy} has no batch controller; run it with InProcessRollout")
        episodes: list[Episode | None] = [None] * len(variants)
        by_family: dict[str, list[int]] = {}
        for i, v in enumerate(variants):
            by_family.setdefault(v.family, []).append(i)
        dt = self.config.control_period
        for name, indices in by_family.items():
            world = self.worlds.get(name) or self.worlds.setdefault(name, BatchWorld(name, self.batch_size, self.config))
            for start in range(0, len(indices), self.batch_size):
                chunk = indices[start:start + self.batch_size]
                controller = pc.batch_controller([weights[i] for i in chunk], dt)  # validates each W
                for i, episode in zip(chunk, run_batch(world, [variants[i] for i in chunk], controller, duration)):
                    episodes[i] = episode
        return episodes

    def close(self) -> None:
        for world in self.worlds.values():
            world.close()
        self.worlds = {}
