"""controller_node: the task-space controller between the policy node and any arm under ros2_control.

Robot side (what a ros2_control arm with a joint state broadcaster and a velocity forward command controller
offers; the simulated arm, ``arm_node``, offers the same):

* subscribes ``robot_description`` (std_msgs/String, transient local: the URDF; the controller is built from the
  first one) and ``joint_states`` (sensor_msgs/JointState, matched by joint name);
* publishes ``<controller>/commands`` (std_msgs/Float64MultiArray: a velocity in rad/s per joint of ``joints``,
  in that order) once per ``joint_states`` message, and zero velocity every ``1 / control_rate`` s while no
  ``joint_states`` has arrived for ``state_timeout`` s (a forward controller holds its last command).

Policy side (what the simulator's sim_node offers the policy):

* publishes ``arm_state`` (tbtl_msgs/ArmState, sensor-data QoS) per ``joint_states``: the flange's task-plane
  state from the joints (:class:`~tbtl_control.core.task_space.TaskSpaceController`, Pinocchio), stamped with the
  joint state's stamp, with the episode's tick and time;
* subscribes ``ee_accel_cmd`` (geometry_msgs/AccelStamped, linear.x / linear.z in m/s^2).

Episodes: ``start_episode`` (std_srvs/Trigger) starts one at the next joint state (tick 0: the controller's
reference at the flange, its orientation held), ``stop_episode`` ends it; it ends by itself after
``episode_duration`` s. Its time is the joint states' stamps since tick 0. Outside an episode, and in one whose
command is missing (none received within ``command_timeout`` s, by this node's clock, before the joint state),
not two finite numbers, or the joints' state is not finite, the command is the safe stop: zero velocity.
With ``lockstep`` (a simulated arm that waits for its command: ``arm_node`` in mode lockstep) a joint state of an
episode is answered once the policy's acceleration stamped with that joint state's stamp has arrived (no timeout:
the arm waits; the state is sent to the policy again every ``command_timeout`` s until it answers), the episode's
time is its tick over ``control_rate`` (the in-process rollout's), ``start_episode`` starts it at the newest joint
state at once, and outside an episode no command is sent (the arm waits for the next episode). So the episode runs
as the in-process rollout on the articulated arm does, tick for tick.
The joint limits are the URDF's tightened by ``limits_file`` (ros2_control's joint_limits format; default: the
LBR iiwa 14 R820's shipped with this package; "" for the URDF's alone).
"""

from __future__ import annotations

import threading
import time

import numpy as np
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from tbtl_common.ros.lifecycle import run_node
from tbtl_common.ros.parameters import check_ranges, declare, double, integer, typed
from tbtl_control.core.joint_limits import LBR_IIWA_14_R820
from tbtl_control.core.task_plane import ArmLimits
from tbtl_control.core.task_space import ControllerConfig, TaskSpaceController
from tbtl_msgs.msg import ArmState

FRAME_ID = "tbtl_home"
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


PARAMETERS = {
    "control_rate": double("Hz: the joint states' rate (one controller tick per joint state)", 120.0, 1.0, 2000.0),
    "reference_substeps": integer("Euler steps per tick of the reference (the ideal end-effector's: physics_rate / "
                                  "control_rate)", 2, 1, 1000),
    "flange_frame": typed(ParameterType.PARAMETER_STRING, "the URDF frame that carries the end-effector",
                           "lbr_iiwa_link_7"),
    "task_origin": typed(ParameterType.PARAMETER_DOUBLE_ARRAY, "m, [x, y, z] of tbtl_home (the flange's home "
                          "position) in the robot's base frame; its axes are the base's (x forward, z up)",
                          [0.0, 0.55, 0.5]),
    "limits_file": typed(ParameterType.PARAMETER_STRING, "ros2_control joint_limits file that tightens the URDF's "
                          "limits (default: the LBR iiwa 14 R820's; \"\" = the URDF's alone)", str(LBR_IIWA_14_R820)),
    "controller": typed(ParameterType.PARAMETER_STRING, "the forward command controller: <controller>/commands",
                         "forward_velocity_controller"),
    "joints": typed(ParameterType.PARAMETER_STRING_ARRAY, "the command's joint order, as the controller's "
                    "configuration lists them; not set = the URDF's", Parameter.Type.STRING_ARRAY),
    "command_timeout": double("s (this node's clock): an acceleration older than this gives zero velocity",
                               0.05, 0.001, 10.0),
    "state_timeout": double("s: no joint state for this long and zero velocity is published at control_rate",
                             0.1, 0.001, 10.0),
    "episode_duration": double("s, an episode's length", 5.0, 0.01, 600.0),
    "max_acceleration": double("m/s^2, per-axis limit of the reference's acceleration (the task's)", 40.0, 0.1, 1e3),
    "max_speed": double("m/s, per-axis limit of the reference's speed", 4.0, 0.01, 100.0),
    "lockstep": typed(ParameterType.PARAMETER_BOOL, "answer each joint state of an episode with the command for the "
                      "policy's acceleration of that state (a simulated arm in lockstep; module docstring)", False),
}


class ControllerNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs) -> None:
        super().__init__("controller_node", namespace="/tbtl", **kwargs)
        self.values = declare(self, PARAMETERS)
        check_ranges(self.values, PARAMETERS)
        if len(self.values["task_origin"]) != 3:
            raise ValueError(f"task_origin must be [x, y, z], got {list(self.values['task_origin'])}")
        self.controller: TaskSpaceController | None = None
        self._lock = threading.Lock()
        self._accel: tuple[np.ndarray, float, int] | None = None  # (m/s^2, arrival (monotonic), its stamp in ns)
        self.lockstep = bool(self.values["lockstep"])
        self._newest: tuple[JointState, np.ndarray, np.ndarray] | None = None  # lockstep: the newest joint state
        self._pending: dict | None = None  # lockstep: the joint state waiting for its acceleration
        self._episode: dict | None = None  # {"id", "start_ns", "tick"}; None: idle
        self._start_requested = False
        self._episode_id = 0
        self._last_state = time.monotonic()
        self.state_pub = self.create_publisher(ArmState, "arm_state", qos_profile_sensor_data)
        self.command_pub = self.create_publisher(Float64MultiArray, f"{self.values['controller']}/commands",
                                                 COMMAND_QOS)
        self.create_subscription(String, "robot_description", self._on_description, DESCRIPTION_QOS)
        self.create_subscription(JointState, "joint_states", self._on_joint_state, qos_profile_sensor_data)
        self.create_subscription(AccelStamped, "ee_accel_cmd", self._on_accel, COMMAND_QOS)
        self.create_service(Trigger, "start_episode", self._on_start)
        self.create_service(Trigger, "stop_episode", self._on_stop)
        # the watchdog: zero velocity at the control rate without joint states; in lockstep, the waiting state resent
        self.create_timer(self.values["command_timeout"] if self.lockstep else 1.0 / self.values["control_rate"],
                          self._watchdog)
        self.get_logger().info("waiting for robot_description and joint_states")

    # ---------------------------------------------------------------- robot
    def _on_description(self, msg: String) -> None:
        if self.controller is not None:
            return
        v = self.values
        try:
            controller = TaskSpaceController(
                msg.data, v["flange_frame"], v["task_origin"],
                ControllerConfig(period=1.0 / v["control_rate"], reference_substeps=v["reference_substeps"],
                                 plane=ArmLimits(v["max_acceleration"], v["max_speed"])),
                limits_file=v["limits_file"] or None)
        except (ValueError, RuntimeError) as error:
            self.get_logger().error(f"robot_description refused: {error}")
            return
        order = list(v["joints"] or controller.limits.names)
        if sorted(order) != sorted(controller.limits.names):
            self.get_logger().error(f"parameter joints {order} must list each joint of the URDF once: "
                                    f"{', '.join(controller.limits.names)}")
            return
        self._order = [controller.limits.names.index(n) for n in order]
        with self._lock:
            self.controller = controller
        self.get_logger().info(f"ready: {len(order)} joints, flange {v['flange_frame']}, velocity limits "
                               f"{np.degrees(controller.limits.velocity).round(0).tolist()} deg/s")

    def _on_joint_state(self, msg: JointState) -> None:
        self._last_state = time.monotonic()
        with self._lock:
            c = self.controller
            if c is None:
                return
            q, qdot = self._joints(msg, c.limits.names)
            if q is None:
                self._publish_command(np.zeros(c.joint_count))
                return
            if self.lockstep:
                if self._newest is None or not _same_state(self._newest[0], msg):  # not the waiting state again
                    self._newest = (msg, q, qdot)
                    self._lockstep_state(msg, q, qdot)
                return
            episode = self._tick_episode(msg, q)
            state = c.measure(q, qdot)
            self._publish_state(msg, state, episode)
            accel = self._accel
            fresh = (episode is not None and accel is not None
                     and time.monotonic() - accel[1] <= self.values["command_timeout"])
            command = c.command(q, qdot, accel[0]) if fresh else c.brake(q, qdot)
            self._publish_command(command)

    def _lockstep_state(self, msg: JointState, q: np.ndarray, qdot: np.ndarray) -> None:
        """Lockstep (caller holds the lock): the state to the policy; in an episode, the command waits for the
        acceleration stamped with this joint state's stamp."""
        episode = self._tick_episode(msg, q)
        self._publish_state(msg, self.controller.measure(q, qdot), episode)
        self._pending = None
        if episode is not None:
            self._pending = {"stamp_ns": _stamp_ns(msg), "q": q, "qdot": qdot, "msg": msg,
                             "sent": time.monotonic(), "state": self._last_published}
            accel = self._accel
            if accel is not None and accel[2] == self._pending["stamp_ns"]:
                self._answer_pending(accel[0])

    def _answer_pending(self, accel: np.ndarray) -> None:
        pending, self._pending = self._pending, None
        self._publish_command(self.controller.command(pending["q"], pending["qdot"], accel))

    def _joints(self, msg: JointState, names) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The message's positions and velocities in the model's joint order; None if a joint is missing or not
        finite."""
        index = {n: i for i, n in enumerate(msg.name)}
        if any(n not in index for n in names) or len(msg.velocity) != len(msg.name):
            return None, None
        q = np.array([msg.position[index[n]] for n in names])
        qdot = np.array([msg.velocity[index[n]] for n in names])
        return (q, qdot) if np.isfinite(q).all() and np.isfinite(qdot).all() else (None, None)

    def _watchdog(self) -> None:
        if self.lockstep:  # the arm waits for its command: the waiting state goes to the policy again
            with self._lock:
                pending = self._pending
                if pending is not None and time.monotonic() - pending["sent"] > self.values["command_timeout"]:
                    pending["sent"] = time.monotonic()
                    self.state_pub.publish(pending["state"])
            return
        if self.controller is not None and time.monotonic() - self._last_state > self.values["state_timeout"]:
            self._publish_command(np.zeros(self.controller.joint_count))

    def _publish_command(self, velocities: np.ndarray) -> None:
        self.command_pub.publish(Float64MultiArray(data=[float(velocities[j]) for j in self._order]))

    # ---------------------------------------------------------------- policy and episodes
    def _on_accel(self, msg: AccelStamped) -> None:
        accel = np.array([msg.accel.linear.x, msg.accel.linear.z])
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not self.lockstep:
            self._accel = (accel, time.monotonic(), stamp)
            return
        with self._lock:
            self._accel = (accel, time.monotonic(), stamp)
            if self._pending is not None and self._pending["stamp_ns"] == stamp:
                if np.isfinite(accel).all():
                    self._answer_pending(accel)
                else:
                    self._pending = None
                    self._publish_command(self.controller.brake(self._newest[1], self._newest[2]))

    def _on_start(self, request: Trigger.Request, response: Trigger.Response):
        if self.controller is None:
            response.success, response.message = False, "no robot_description yet"
            return response
        with self._lock:
            self._start_requested = True
            self._accel = None
            if self.lockstep:
                if self._newest is None:
                    self._start_requested = False
                    response.success, response.message = False, "no joint state yet"
                    return response
                self._lockstep_state(*self._newest)
                response.success, response.message = True, "the episode started at the newest joint state"
                return response
        response.success, response.message = True, "the episode starts at the next joint state"
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response):
        with self._lock:
            running, self._episode, self._start_requested = self._episode is not None, None, False
            self._pending = None
        response.success, response.message = True, "stopped" if running else "no episode was running"
        return response

    def _tick_episode(self, msg: JointState, q: np.ndarray) -> dict | None:
        """The episode this joint state belongs to (caller holds the lock), started or ended here."""
        now_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._start_requested:
            self._start_requested = False
            self._episode_id += 1
            self._episode = {"id": self._episode_id, "start_ns": now_ns, "tick": -1}
            self.controller.reset(q)
        episode = self._episode
        if episode is None:
            return None
        episode["tick"] += 1
        episode["time"] = (episode["tick"] * (1.0 / self.values["control_rate"]) if self.lockstep
                           else (now_ns - episode["start_ns"]) / 1e9)
        if episode["time"] > self.values["episode_duration"] + 1e-9:
            self._episode = None
            return None
        return episode

    def _publish_state(self, msg: JointState, state, episode: dict | None) -> None:
        out = ArmState()
        out.header.stamp, out.header.frame_id = msg.header.stamp, FRAME_ID
        out.in_episode = episode is not None
        out.episode_id = episode["id"] if episode else self._episode_id
        out.tick = episode["tick"] if episode else 0
        out.episode_time = episode["time"] if episode else 0.0
        out.position, out.velocity = state.position.tolist(), state.velocity.tolist()
        self.state_pub.publish(out)
        self._last_published = out


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _same_state(a: JointState, b: JointState) -> bool:
    """The same joint state sent again (a lockstep arm's waiting state): stamp, positions and velocities equal (after
    a reset the stamps start again at 0)."""
    return (_stamp_ns(a) == _stamp_ns(b) and list(a.position) == list(b.position)
            and list(a.velocity) == list(b.velocity))


def main(args=None) -> None:
    # A SingleThreadedExecutor: every callback is in the node's one mutually exclusive group, so more threads would
    # run nothing at once, and rclpy's MultiThreadedExecutor keeps its spinning thread near a full core rebuilding
    # wait sets: a lockstep episode on it runs at 2-20 ticks/s, on this one 600 ticks take about 3 s (docs/journal.md).
    run_node("controller_node", ControllerNode, lambda _node: SingleThreadedExecutor(),
             lambda _node: False, args)


if __name__ == "__main__":
    main()
