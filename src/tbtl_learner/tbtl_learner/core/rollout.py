"""In-process rollout: (task variant, W, seed, policy class) -> Episode (result + trajectory). Deterministic."""

from __future__ import annotations

import numpy as np

from tbtl_learner.core.policy_classes import policy_class
from tbtl_sim.core.episode import Episode, run_episode
from tbtl_sim.core.physics import ArmWorld, PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION, TaskVariant


class InProcessRollout:
    """Runs episodes of a policy class (default the RBF+PD network) in one pybullet world owned by this object."""

    def __init__(self, config: PhysicsConfig | None = None) -> None:
        self.world = ArmWorld(config)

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
    ) -> Episode:
        """One episode of ``variant`` under the policy with weights ``weights`` (RBF+PD: 28 x 2; other
        classes of :mod:`tbtl_learner.core.policy_classes` by name)."""
        controller = policy_class(policy).make_controller(weights, self.control_period)
        return run_episode(self.world, variant, controller, duration, seed, observation_noise)

    def close(self) -> None:
        self.world.close()
