"""ROS parameters shared by the nodes that simulate or evaluate the world: declared, read, validated.

``WORLD_PARAMETERS`` (rates, limits, string) are read by sim_node (the world it simulates) and
learner_node (the world of its in-process, pool and Ray evaluators, and the control period of the
policies it sends); the shipped parameter file sets them once for every node (its ``/**``
section), so the learner can never learn in another world than the one the sim node runs.

A node's parameters become its typed config through one function (``*_config(values)``), which
raises ``ValueError`` naming the bad value; the node calls it at start-up and again, with the
changed values, in its set-parameters callback, so a value refused on a change is refused at
start-up as well.
"""

from __future__ import annotations

from collections.abc import Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node

from tbtl_sim.core.physics import ArmLimits, PhysicsConfig, StringModel


def double(description: str, default: float, low: float, high: float, read_only: bool = True) -> tuple:
    """(default, descriptor) of a float parameter with its range."""
    return default, ParameterDescriptor(
        description=description, type=ParameterType.PARAMETER_DOUBLE, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high))],
    )


def integer(description: str, default: int, low: int, high: int, read_only: bool = True) -> tuple:
    """(default, descriptor) of an integer parameter with its range."""
    return default, ParameterDescriptor(
        description=description, type=ParameterType.PARAMETER_INTEGER, read_only=read_only,
        integer_range=[IntegerRange(from_value=int(low), to_value=int(high), step=1)],
    )


def text(description: str, default: str, read_only: bool = True) -> tuple:
    return default, ParameterDescriptor(description=description, type=ParameterType.PARAMETER_STRING,
                                        read_only=read_only)


def declare(node: Node, parameters: Mapping[str, tuple]) -> dict:
    """Declare every parameter (name -> (default, descriptor)); their values by name (None: declared with a
    type and no default, and not set)."""
    return {name: node.declare_parameter(name, default, descriptor).value
            for name, (default, descriptor) in parameters.items()}


def check_ranges(values: Mapping, parameters: Mapping[str, tuple]) -> None:
    """``ValueError`` naming the first value outside its descriptor's range: the declared ranges are the one
    statement of what a parameter accepts, at start-up and on every change alike."""
    for name, (_, descriptor) in parameters.items():
        value = values.get(name)
        for allowed in (*descriptor.floating_point_range, *descriptor.integer_range):
            if value is not None and not allowed.from_value <= value <= allowed.to_value:
                raise ValueError(f"{name} = {value} is outside [{allowed.from_value:g}, {allowed.to_value:g}] "
                                 f"({descriptor.description})")


WORLD_PARAMETERS = {
    "physics_rate": double("Hz, pybullet steps per second (a whole multiple of control_rate)", 240.0, 1.0, 20000.0),
    "control_rate": double("Hz, control ticks per second (the policies' control period is its inverse)",
                           120.0, 1.0, 2000.0),
    "max_acceleration": double("m/s^2, per-axis limit of the end-effector's acceleration", 40.0, 0.1, 1000.0),
    "max_speed": double("m/s, per-axis limit of the end-effector's speed", 4.0, 0.01, 100.0),
    "workspace_x": ([-0.7, 0.7], ParameterDescriptor(
        description="m, [low, high] of the end-effector's x around home (must contain 0)", read_only=True,
        type=ParameterType.PARAMETER_DOUBLE_ARRAY)),
    "workspace_z": ([-0.5, 0.5], ParameterDescriptor(
        description="m, [low, high] of the end-effector's z around home (must contain 0)", read_only=True,
        type=ParameterType.PARAMETER_DOUBLE_ARRAY)),
    "string_stiffness": double("N/m, spring constant of the stretched string", 100.0, 1.0, 1.0e5),
    "string_damping": double("N s/m, damping of the stretched string", 0.5, 0.0, 1.0e3),
    "arm": text("what moves the end-effector: ideal (ideal IK, paper Sec. 4.1) | iiwa (the 7-joint KUKA LBR iiwa "
                "of pybullet_data, joint-space control: tbtl_sim.core.arm)", "ideal"),
}


def physics_config(values: Mapping) -> PhysicsConfig:
    """The world of ``WORLD_PARAMETERS``' values; ``ValueError`` naming a bad one."""
    workspace = {}
    for name in ("workspace_x", "workspace_z"):
        interval = tuple(float(v) for v in values[name])
        if len(interval) != 2:
            raise ValueError(f"{name} must be [low, high], got {list(interval)}")
        workspace[name] = interval
    limits = ArmLimits(float(values["max_acceleration"]), float(values["max_speed"]), **workspace)
    string = StringModel(float(values["string_stiffness"]), float(values["string_damping"]))
    return PhysicsConfig(float(values["physics_rate"]), float(values["control_rate"]), limits, string,
                         str(values.get("arm", "ideal")))
