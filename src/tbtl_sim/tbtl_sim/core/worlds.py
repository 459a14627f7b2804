"""The world a PhysicsConfig asks for: the ideal end-effector or the 7-joint arm (``PhysicsConfig.arm``)."""

from __future__ import annotations

from tbtl_sim.core.arm import ArticulatedArmWorld
from tbtl_sim.core.physics import ArmWorld, PhysicsConfig


def make_world(config: PhysicsConfig | None = None, scene_cache: int = 64) -> ArmWorld:
    """:class:`~tbtl_sim.core.physics.ArmWorld` (ideal IK) or, for ``arm="iiwa"``,
    :class:`~tbtl_sim.core.arm.ArticulatedArmWorld`."""
    config = config or PhysicsConfig()
    if config.arm == "ideal":
        return ArmWorld(config, scene_cache)
    return ArticulatedArmWorld(config, scene_cache)
