"""arm_node: the simulated KUKA LBR iiwa as a robot under ros2_control offers itself (thin: messages and time).

What a real arm with ros2_control, a joint state broadcaster and a velocity forward command controller offers,
and only that, so the controller node cannot tell the two apart:

* ``joint_states`` (sensor_msgs/JointState: position rad, velocity rad/s, effort N m; reliable, depth 10, as the
  joint state broadcaster publishes) every control tick, stamped with this node's wall clock (``mode``
  lockstep: the simulation's time);
* ``<controller>/commands`` (std_msgs/Float64MultiArray: one velocity in rad/s per joint of ``joints``, in that
  order, as the forward command controller's configuration lists them), subscribed;
* ``robot_description`` (std_msgs/String: the URDF; reliable, transient local, as robot_state_publisher offers
  it).

The world (:class:`tbtl_sim.core.arm.ArticulatedArmWorld`, its joint-level interface ``step_joints``) runs in
one of two modes (parameter ``mode``):

* ``realtime`` (default): on the wall clock at ``control_rate``, free-running as hardware does: each tick drives
  the joints to the newest command, or to zero velocity when none arrived within ``command_timeout`` s (a hardware
  interface's command watchdog) or it is not one finite number per joint;
* ``lockstep``: a tick per command. The joint state of tick k (stamped k / ``control_rate`` s, the simulation's
  time since the last reset) is published, and the arm waits: the next command (zero velocity if it is not one
  finite number per joint) drives the joints for one tick, and the state of tick k + 1 follows. While it waits,
  the state is published again every ``republish_period`` s (same stamp), for a subscriber that joined late or a
  message lost. With ``controller_node`` in lockstep the episode then runs as the in-process rollout does, tick
  for tick; ``markers`` are kept for ``MARKER_DEPTH_LOCKSTEP`` ticks, so that a reader who falls behind misses
  none of the ball's positions. The scene of ``family`` / ``task_parameters`` (cup, ball, string) is built
at start and rebuilt, with the arm at home, by ``reset_task`` (tbtl_msgs/ResetTask); ``markers`` show it.
"""

from __future__ import annotations

import threading
import time

import numpy as np
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import MarkerArray

from tbtl_common.ros.lifecycle import run_node
from tbtl_common.ros.parameters import check_ranges, declare, double, integer, text, typed
from tbtl_msgs.srv import ResetTask
from tbtl_sim.core.arm import ArticulatedArmWorld
from tbtl_sim.core.families import ALL_FAMILIES
from tbtl_sim.core.physics import MAX_PHYSICS_RATE, PhysicsConfig
from tbtl_sim.core.tasks import TaskVariant, source_variants
from tbtl_sim.ros.messages import scene_markers, variant_of

JOINT_STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MARKER_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
MARKER_DEPTH_LOCKSTEP = 1000  # ticks of markers kept for a slow reader in lockstep (the episode waits for no reader)
MODES = ("realtime", "lockstep")

PARAMETERS = {
    "family": text("skill family of the initial scene: reach | throw | bic | cast | strike", "reach"),
    "task_parameters": typed(ParameterType.PARAMETER_DOUBLE_ARRAY, "initial scene's task parameters in the family's "
                             "order (SI units); not set = the family's first source variant", Parameter.Type.DOUBLE_ARRAY),
    "control_rate": double("Hz (wall), ticks per second: joint_states published, commands applied", 120.0, 1.0, 1000.0),
    "physics_rate": double("Hz, pybullet steps per second (a whole multiple of control_rate)", 240.0, 1.0,
                           MAX_PHYSICS_RATE),
    "controller": text("name of the forward command controller: commands on <controller>/commands",
                       "forward_velocity_controller"),
    "joints": typed(ParameterType.PARAMETER_STRING_ARRAY, "the command's joint order, as the controller's "
                    "configuration lists them; not set = the URDF's", Parameter.Type.STRING_ARRAY),
    "command_timeout": double("s (wall): a command older than this is not applied (zero velocity instead)",
                              0.1, 0.001, 10.0),
    "mode": text("realtime (free-running on the wall clock) | lockstep (a tick per command)", "realtime"),
    "republish_period": double("s (wall), lockstep: the waiting state is published again this often", 0.1, 0.001,
                               10.0),
    "marker_every": integer("ticks between scene markers while someone subscribes (0 = never)", 4, 0, 1_000_000),
}


class ArmNode(Node):
    """The simulated arm; see the module docstring."""

    def __init__(self, **kwargs) -> None:
        super().__init__("arm_node", namespace="/tbtl", **kwargs)
        values = declare(self, PARAMETERS)
        check_ranges(values, PARAMETERS)
        family = values["family"]
        if values["mode"] not in MODES:
            raise ValueError(f"parameter mode must be one of {MODES}, got {values['mode']!r}")
        self.lockstep = values["mode"] == "lockstep"
        if family not in ALL_FAMILIES:
            raise ValueError(f"parameter family must be one of {ALL_FAMILIES}, got {family!r}")
        task = values["task_parameters"]
        self.variant = source_variants(family, 1)[0] if task is None else TaskVariant(family, tuple(task))
        self.world = ArticulatedArmWorld(PhysicsConfig(values["physics_rate"], values["control_rate"], arm="iiwa"))
        self.world.reset(self.variant.scene())
        names = self.world.joint_names
        order = list(values["joints"] or names)
        if sorted(order) != sorted(names):
            raise ValueError(f"parameter joints must list each of the arm's joints once ({', '.join(names)}), got "
                             f"{order}")
        self._order = [names.index(n) for n in order]  # command index i -> the world's joint
        self._period = 1.0 / values["control_rate"]
        self._command_timeout = values["command_timeout"]
        self._marker_every = values["marker_every"]
        self._lock = threading.Lock()  # the world: the tick thread and reset_task
        self._command: tuple[np.ndarray, float] | None = None  # (velocities in the world's order, wall time)
        self._stopping = threading.Event()
        self.joint_pub = self.create_publisher(JointState, "joint_states", JOINT_STATE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "markers", QoSProfile(
            depth=MARKER_DEPTH_LOCKSTEP, reliability=ReliabilityPolicy.RELIABLE) if self.lockstep else MARKER_QOS)
        self._tick = 0  # ticks since the last reset
        self._republish_period = values["republish_period"]
        self._stepped = threading.Event()  # lockstep: a tick ran since the waiting state was published
        description = self.create_publisher(String, "robot_description", DESCRIPTION_QOS)
        description.publish(String(data=self.world.robot_description))
        topic = f"{values['controller']}/commands"
        self.create_subscription(Float64MultiArray, topic, self._on_command, COMMAND_QOS)
        self.create_service(ResetTask, "reset_task", self._on_reset_task)
        self._ticks = threading.Thread(target=self._republish if self.lockstep else self._run, name="arm_node_ticks",
                                       daemon=True)
        self._ticks.start()
        clock = "a tick per command (lockstep)" if self.lockstep else "on the wall clock"
        self.get_logger().info(f"ready: {values['control_rate']:g} Hz {clock}, commands on {topic} "
                               f"(joints {', '.join(order)}), scene {self.variant.family} {self.variant.named()}")

    def _on_command(self, msg: Float64MultiArray) -> None:
        values = np.asarray(msg.data, dtype=float)
        if values.shape != (len(self._order),) or not np.isfinite(values).all():
            self.get_logger().warning(f"command dropped: {len(msg.data)} values (want {len(self._order)} finite "
                                      "ones)", throttle_duration_sec=1.0)
            self._command = None
            if self.lockstep:
                self._lockstep_tick(None)  # the arm holds for the tick the command was for
            return
        velocities = np.zeros(len(self._order))
        velocities[self._order] = values
        self._command = (velocities, time.monotonic())
        if self.lockstep:
            self._lockstep_tick(velocities)

    def _lockstep_tick(self, velocities: np.ndarray | None) -> None:
        """Lockstep: one tick driven by ``velocities`` (None: zero velocity), then its state."""
        with self._lock:
            self.world.step_joints(velocities if velocities is not None else np.zeros(len(self._order)))
            self._tick += 1
            self._publish_state()
        self._stepped.set()

    def _sim_stamp(self):
        ns = round(self._tick * self._period * 1e9)
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish_state(self) -> None:
        """The joint state of the current tick, and the markers when due (caller holds the lock)."""
        w = self.world
        stamp = self._sim_stamp() if self.lockstep else self.get_clock().now().to_msg()
        msg = JointState(name=list(w.joint_names), position=w.joint_positions.tolist(),
                         velocity=w.joint_velocities.tolist(), effort=w.joint_efforts.tolist())
        msg.header.stamp = stamp
        self.joint_pub.publish(msg)
        self._last_state = msg
        if (self._marker_every and self._tick % self._marker_every == 0
                and self.marker_pub.get_subscription_count() > 0):
            self.marker_pub.publish(scene_markers(self.variant, w.ee_position, w.ball_position, w.string_stretch,
                                                  stamp, w.link_positions()))

    def _republish(self) -> None:
        """Lockstep: the state of tick 0, then, while no command comes, the waiting state again every period."""
        with self._lock:
            self._publish_state()
        while not self._stopping.wait(self._republish_period):
            if self._stepped.is_set():
                self._stepped.clear()
                continue
            with self._lock:
                self.joint_pub.publish(self._last_state)

    def _on_reset_task(self, request: ResetTask.Request, response: ResetTask.Response):
        variant, problem = variant_of(request.task)
        if variant is None:
            response.success, response.message = False, problem
            return response
        with self._lock:
            self.variant = variant
            self.world.reset(variant.scene())
            self._command = None
            self._tick = 0
            if self.lockstep:
                self._publish_state()
        response.success, response.message = True, f"scene {variant.family} {variant.named()}, the arm at home"
        return response

    def _run(self) -> None:
        """Realtime: the ticks, the newest fresh command to the joints, then their state (module docstring)."""
        next_tick = time.monotonic()
        while not self._stopping.is_set():
            command = self._command
            fresh = command is not None and time.monotonic() - command[1] <= self._command_timeout
            with self._lock:
                self.world.step_joints(command[0] if fresh else np.zeros(len(self._order)))
                self._tick += 1
                self._publish_state()
            next_tick += self._period
            delay = next_tick - time.monotonic()
            if delay > 0:
                self._stopping.wait(delay)
            else:
                next_tick = time.monotonic()  # late: the next tick from now, no burst to catch up

    def stop_ticks(self) -> bool:
        self._stopping.set()
        self._ticks.join(timeout=5.0)
        return False

    def destroy_node(self) -> None:
        self.stop_ticks()
        self.world.close()
        super().destroy_node()


def main(args=None) -> None:
    # A SingleThreadedExecutor, as controller_node's (its main says why).
    run_node("arm_node", ArmNode, lambda _node: SingleThreadedExecutor(), ArmNode.stop_ticks, args)


if __name__ == "__main__":
    main()
