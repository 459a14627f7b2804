"""In-process rollout: (task variant, W, seed, policy class) -> Episode (result + trajectory). Deterministic."""

from __future__ import annotations

import numpy as np

from tbtl_learner.policy_classes import policy_class
from tbtl_policy.network import DEFAULT_BASIS, RbfBasis, RbfPdPolicy
from tbtl_sim.episode import Episode, run_episode
from tbtl_sim.physics import ArmWorld, PhysicsConfig
from tbtl_sim.tasks import EPISODE_DURATION, TaskVariant


class InProcessRollout:
    """Runs episodes of the RBF+PD policy in one pybullet world owned by this object."""

    def __init__(self, config: PhysicsConfig | None = None, basis: RbfBasis = DEFAULT_BASIS) -> None:
        self.world = ArmWorld(config)
        self.basis = basis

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
        classes of :mod:`tbtl_learner.policy_classes` by name)."""
        if policy == "rbf_pd":
            controller = RbfPdPolicy(weights, self.control_period, self.basis)
        else:
            pc = policy_class(policy)
            controller = pc.controller(pc.repair(weights)[0], self.control_period)
        return run_episode(self.world, variant, controller, duration, seed, observation_noise)

    def close(self) -> None:
        self.world.close()
