"""sim_node: the pybullet world as a ROS 2 node (thin: messages, parameters and time only).

Publishes ``arm_state`` (tbtl_msgs/ArmState, sensor-data QoS) every control tick of an episode and
at ``idle_rate`` Hz between episodes, ``/clock`` in lockstep mode, and ``markers``
(visualization_msgs/MarkerArray) for RViz. Subscribes to ``ee_accel_cmd``
(geometry_msgs/AccelStamped, linear.x and linear.z in m/s^2, stamped with the ArmState stamp it
answers). Service ``reset_task`` (tbtl_msgs/ResetTask); action ``run_episode``
(tbtl_msgs/RunEpisode). All names are relative: the default namespace is ``/tbtl``.

Modes:
* ``lockstep`` (learning): the world advances one tick only when the command stamped with the
  current tick's time has arrived. Sim time (``/clock``) is the number of ticks published times
  the control period, so nodes with ``use_sim_time`` follow the ticks. The cost equals the
  in-process cost for the same task and weights.
* ``realtime`` (a live demo): ticks on the wall clock; each tick uses the latest command.

Watchdog: a command that does not arrive within ``watchdog_timeout`` (lockstep: wall time waited
for the tick's command; realtime: age of the latest command) is counted as a timeout, and the
end-effector is braked to rest for that tick (at most ``max_acceleration``). After
``max_consecutive_timeouts`` timeouts in a row the episode ends with a fault.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from tbtl_msgs.action import RunEpisode
from tbtl_msgs.msg import ArmState
from tbtl_msgs.srv import ResetTask
from tbtl_sim.episode import EpisodeRecorder, tick_count
from tbtl_sim.messages import FRAME_ID, scene_markers, stamp, stamp_ns, to_result_message
from tbtl_sim.physics import ArmLimits, ArmWorld, PhysicsConfig, StringModel
from tbtl_sim.tasks import EPISODE_DURATION, FAMILIES, TaskVariant, source_variants

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
RESULT_TIMEOUT = 60  # s: how long a finished episode's result is kept for its client
STATE_RESEND_PERIOD = 0.05  # s (wall): lockstep re-publishes a tick's state while waiting (sensor QoS may drop)


@dataclass(frozen=True)
class SimNodeConfig:
    """The sim node's parameters (see ``PARAMETERS``)."""

    family: str
    task_parameters: tuple[float, ...]
    mode: str
    physics: PhysicsConfig
    episode_duration: float
    watchdog_timeout: float
    max_consecutive_timeouts: int
    feedback_every: int
    marker_every: int
    idle_rate: float


def _double(description, default, low, high, read_only=True):
    return default, ParameterDescriptor(
        description=description, type=ParameterType.PARAMETER_DOUBLE, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high))],
    )


PARAMETERS = {
    "family": ("reach", ParameterDescriptor(
        description="skill family of the initial task: reach | throw | bic | cast", read_only=True,
        type=ParameterType.PARAMETER_STRING)),
    "task_parameters": ([0.0], ParameterDescriptor(
        description="initial task's parameter values in the family's order (SI units); [] or [0.0] = the "
                    "family's first source variant", read_only=True, type=ParameterType.PARAMETER_DOUBLE_ARRAY)),
    "mode": ("lockstep", ParameterDescriptor(
        description="lockstep (advance a tick when its command arrived; publishes /clock) | realtime (wall clock)",
        read_only=True, type=ParameterType.PARAMETER_STRING)),
    "physics_rate": _double("Hz, pybullet steps per second (a whole multiple of control_rate)", 240.0, 1.0, 20000.0),
    "control_rate": _double("Hz, control ticks per second", 120.0, 1.0, 2000.0),
    "max_acceleration": _double("m/s^2, per-axis limit of the end-effector's acceleration", 40.0, 0.1, 1000.0),
    "max_speed": _double("m/s, per-axis limit of the end-effector's speed", 4.0, 0.01, 100.0),
    "workspace_x": ([-0.7, 0.7], ParameterDescriptor(
        description="m, [low, high] of the end-effector's x around home (must contain 0)", read_only=True,
        type=ParameterType.PARAMETER_DOUBLE_ARRAY)),
    "workspace_z": ([-0.5, 0.5], ParameterDescriptor(
        description="m, [low, high] of the end-effector's z around home (must contain 0)", read_only=True,
        type=ParameterType.PARAMETER_DOUBLE_ARRAY)),
    "string_stiffness": _double("N/m, spring constant of the stretched string", 100.0, 1.0, 1.0e5),
    "string_damping": _double("N s/m, damping of the stretched string", 0.5, 0.0, 1.0e3),
    "episode_duration": _double("s, episode length T when a RunEpisode goal gives 0", EPISODE_DURATION, 0.01, 600.0),
    "watchdog_timeout": _double(
        "s (wall), lockstep: how long to wait for a tick's command; realtime: the oldest command still used",
        0.5, 0.001, 60.0, read_only=False),
    "max_consecutive_timeouts": (3, ParameterDescriptor(
        description="timeouts in a row after which the episode ends with a fault", read_only=False,
        type=ParameterType.PARAMETER_INTEGER)),
    "feedback_every": (12, ParameterDescriptor(
        description="ticks between RunEpisode feedback messages", read_only=False,
        type=ParameterType.PARAMETER_INTEGER)),
    "marker_every": (4, ParameterDescriptor(
        description="ticks between scene markers while someone subscribes (0 = never)", read_only=False,
        type=ParameterType.PARAMETER_INTEGER)),
    "idle_rate": _double("Hz (wall), arm_state rate between episodes", 10.0, 0.1, 1000.0),
}


def variant_or_default(family: str, values) -> TaskVariant:
    """The task given by the parameters; fewer than two values (the default [0.0]) = the family's
    first source variant (every family takes two parameters)."""
    values = [float(v) for v in values]
    if len(values) <= 1:
        return source_variants(family, 1)[0]
    return TaskVariant(family, tuple(values))


class SimNode(Node):
    """The simulator node; see the module docstring."""

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_node", namespace="/tbtl", **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        self.config = self._read_config()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.world = ArmWorld(self.config.physics)
        self.variant = variant_or_default(self.config.family, self.config.task_parameters)
        self.world.reset(self.variant.scene())
        self._period_ns = int(round(1e9 / self.config.physics.control_rate))
        self._clock_ticks = 0
        self._episode_id = 0
        self._busy = threading.Lock()  # held while an episode runs
        self._expected_stamp = -1
        self._command: np.ndarray | None = None
        self._latest_command: tuple[np.ndarray, float] | None = None  # (accel, wall time received)

        self.state_pub = self.create_publisher(ArmState, "arm_state", qos_profile_sensor_data)
        self.marker_pub = self.create_publisher(MarkerArray, "markers", 1)
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS) if self.config.mode == "lockstep" else None
        # The command path bypasses the node's executor: the episode thread spins this private node
        # itself while it waits for a tick's command (no thread hand-off on the hot path).
        self._command_node = Node("sim_node_commands", namespace=self.get_namespace(), context=self.context,
                                  start_parameter_services=False)
        self._command_node.create_subscription(AccelStamped, "ee_accel_cmd", self._on_command, COMMAND_QOS)
        self._command_executor = SingleThreadedExecutor(context=self.context)
        self._command_executor.add_node(self._command_node)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(ResetTask, "reset_task", self._on_reset_task, callback_group=services)
        self.create_timer(1.0 / self.config.idle_rate, self._on_idle_timer, callback_group=services)
        self._action = ActionServer(
            self, RunEpisode, "run_episode", execute_callback=self._execute_episode,
            goal_callback=self._on_goal, cancel_callback=lambda _: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup(),
            # Finished goals stay on the status topic this long (rclpy's default is 900 s: a learning
            # run at 2 episodes/s would publish ~1800 of them 3 times per episode).
            result_timeout=RESULT_TIMEOUT,
        )
        self.get_logger().info(
            f"ready: {self.config.mode}, {self.config.physics.control_rate:g} Hz control, "
            f"{self.config.physics.physics_rate:g} Hz physics, task {self.variant.family} {self.variant.named()}"
        )

    # ------------------------------------------------------------------------- parameters
    def _read_config(self) -> SimNodeConfig:
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        mode = g("mode")
        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"parameter mode must be lockstep or realtime, got {mode!r}")
        family = g("family")
        if family not in FAMILIES:
            raise ValueError(f"parameter family must be one of {FAMILIES}, got {family!r}")
        limits = ArmLimits(g("max_acceleration"), g("max_speed"), tuple(g("workspace_x")), tuple(g("workspace_z")))
        physics = PhysicsConfig(g("physics_rate"), g("control_rate"), limits, StringModel(g("string_stiffness"),
                                                                                         g("string_damping")))
        return SimNodeConfig(
            family, tuple(g("task_parameters")), mode, physics, g("episode_duration"), g("watchdog_timeout"),
            g("max_consecutive_timeouts"), g("feedback_every"), g("marker_every"), g("idle_rate"),
        )

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "watchdog_timeout" and not (0.001 <= p.value <= 60.0):
                return SetParametersResult(successful=False, reason="watchdog_timeout must be in [0.001, 60] s")
            if p.name in ("max_consecutive_timeouts", "feedback_every") and p.value < 1:
                return SetParametersResult(successful=False, reason=f"{p.name} must be >= 1")
            if p.name == "marker_every" and p.value < 0:
                return SetParametersResult(successful=False, reason="marker_every must be >= 0")
        updates = {p.name: p.value for p in params}
        c = self.config
        self.config = SimNodeConfig(
            c.family, c.task_parameters, c.mode, c.physics, c.episode_duration,
            updates.get("watchdog_timeout", c.watchdog_timeout),
            updates.get("max_consecutive_timeouts", c.max_consecutive_timeouts),
            updates.get("feedback_every", c.feedback_every), updates.get("marker_every", c.marker_every), c.idle_rate,
        )
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------------- callbacks
    def _on_reset_task(self, request: ResetTask.Request, response: ResetTask.Response):
        spec = request.task
        try:
            variant = TaskVariant.from_named(spec.family, spec.parameter_names, spec.parameter_values)
        except ValueError as error:
            response.success, response.message = False, str(error)
            self.get_logger().warning(f"reset_task rejected: {error}")
            return response
        if not self._busy.acquire(blocking=False):
            response.success, response.message = False, "an episode is running; reset after it ends or cancel it"
            return response
        try:
            self.variant = variant
            self.world.reset(variant.scene())
        finally:
            self._busy.release()
        response.success, response.message = True, f"task {variant.family} {variant.named()}"
        return response

    def _on_command(self, msg: AccelStamped) -> None:
        accel = np.array([msg.accel.linear.x, msg.accel.linear.z])
        self._latest_command = (accel, time.monotonic())
        if stamp_ns(msg.header.stamp) == self._expected_stamp:
            self._command = accel

    def _on_goal(self, goal: RunEpisode.Goal) -> GoalResponse:
        try:
            tick_count(goal.duration or self.config.episode_duration, self.config.physics.control_period)
        except ValueError as error:
            self.get_logger().warning(f"run_episode rejected: {error}")
            return GoalResponse.REJECT
        if self._busy.locked():
            self.get_logger().warning("run_episode rejected: an episode is already running")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_idle_timer(self) -> None:
        if self._busy.locked():
            return
        self._publish_state(in_episode=False, tick=0, episode_time=0.0)
        self._publish_markers()

    # ------------------------------------------------------------------------- episodes
    def _execute_episode(self, goal_handle) -> RunEpisode.Result:
        result = RunEpisode.Result()
        if not self._busy.acquire(blocking=False):
            goal_handle.abort()
            result.result.fault = "an episode is already running"
            return result
        try:
            return self._run_episode(goal_handle, result)
        except Exception as error:  # noqa: BLE001 - report, keep serving
            self.get_logger().error(f"episode failed: {error!r}")
            goal_handle.abort()
            result.result.fault = f"simulator error: {error!r}"
            return result
        finally:
            self._busy.release()

    def _run_episode(self, goal_handle, result: RunEpisode.Result) -> RunEpisode.Result:
        duration = goal_handle.request.duration or self.config.episode_duration  # validated by _on_goal
        physics = self.config.physics
        self._episode_id += 1
        recorder = EpisodeRecorder(self.world, self.variant, duration)
        feedback = RunEpisode.Feedback(ticks_total=recorder.ticks)
        consecutive = 0
        fault = ""
        lockstep = self.config.mode == "lockstep"
        next_wall = time.monotonic()
        while not recorder.done:
            if goal_handle.is_cancel_requested:
                fault = "canceled"
                break
            k = recorder.tick
            if lockstep:
                command = self._lockstep_command(k, recorder.times[k])
            else:
                self._publish_tick(k, recorder.times[k])
                next_wall += physics.control_period
                while (remaining := next_wall - time.monotonic()) > 0.0:
                    self._command_executor.spin_once(timeout_sec=remaining)
                command = self._fresh_latest_command()
            if command is None:
                consecutive += 1
                recorder.step(None)
                if consecutive >= self.config.max_consecutive_timeouts:
                    braking = recorder.brake_to_rest(
                        lambda: self._publish_tick(recorder.tick, recorder.times[recorder.tick]))
                    fault = (f"policy not responding: no command for {consecutive} consecutive ticks "
                             f"(watchdog {self.config.watchdog_timeout:g} s); end-effector braked to rest "
                             f"in {consecutive + braking} ticks")
                    self.get_logger().error(fault)
                    break
            else:
                consecutive = 0
                recorder.step(command)
            if recorder.tick % self.config.feedback_every == 0:
                feedback.tick, feedback.episode_time = recorder.tick, float(recorder.times[recorder.tick])
                goal_handle.publish_feedback(feedback)
            if self.config.marker_every and recorder.tick % self.config.marker_every == 0:
                self._publish_markers()
        # The state after the last tick, then the score.
        self._publish_tick(recorder.tick, recorder.times[recorder.tick], in_episode=False)
        episode = recorder.finish(fault)
        result.result = to_result_message(episode.result, self.get_clock().now().to_msg())
        result.accepted_task = True
        if fault == "canceled":
            goal_handle.canceled()
        elif fault:
            goal_handle.abort()
        else:
            goal_handle.succeed()
        return result

    def _publish_tick(self, k: int, episode_time: float, in_episode: bool = True) -> int:
        """Publish the state of tick k (lockstep: advance sim time by one tick and publish /clock first);
        return its stamp (ns): sim time in lockstep, the node's wall clock in realtime mode."""
        self._clock_ticks += 1
        now = self._clock_ticks * self._period_ns if self.clock_pub is not None else self.get_clock().now().nanoseconds
        self._expected_stamp = now
        self._command = None
        if self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=stamp(now)))
        self._publish_state(in_episode, k, float(episode_time), now)
        return now

    def _lockstep_command(self, k: int, episode_time: float) -> np.ndarray | None:
        """Publish tick k and wait (wall time) for the command stamped with it."""
        now = self._publish_tick(k, episode_time)
        start = time.monotonic()
        deadline = start + self.config.watchdog_timeout
        resend = start + STATE_RESEND_PERIOD
        while self._command is None:
            current = time.monotonic()
            if current >= deadline:
                return None
            if current >= resend:
                self._publish_state(True, k, float(episode_time), now)  # sensor-data QoS may drop a state
                resend = current + STATE_RESEND_PERIOD
            self._command_executor.spin_once(timeout_sec=min(deadline, resend) - current)
        return self._command

    def _fresh_latest_command(self) -> np.ndarray | None:
        latest = self._latest_command
        if latest is None or time.monotonic() - latest[1] > self.config.watchdog_timeout:
            return None
        return latest[0]

    def destroy_node(self) -> None:
        self._command_executor.shutdown(timeout_sec=1.0)
        self._command_node.destroy_node()
        self.world.close()
        super().destroy_node()

    # ------------------------------------------------------------------------- publishing
    def _publish_state(self, in_episode: bool, tick: int, episode_time: float, now_ns: int | None = None) -> None:
        msg = ArmState()
        if now_ns is None:
            now_ns = self._clock_ticks * self._period_ns if self.clock_pub is not None else self.get_clock().now().nanoseconds
        msg.header.stamp = stamp(now_ns)
        msg.header.frame_id = FRAME_ID
        msg.episode_time = episode_time
        msg.tick = tick
        msg.episode_id = self._episode_id
        msg.in_episode = in_episode
        msg.position = self.world.ee_position.tolist()
        msg.velocity = self.world.ee_velocity.tolist()
        self.state_pub.publish(msg)

    def _publish_markers(self) -> None:
        if self.marker_pub.get_subscription_count() == 0:
            return
        w = self.world
        self.marker_pub.publish(scene_markers(self.variant, w.ee_position, w.ball_position, w.string_stretch,
                                              self.get_clock().now().to_msg()))


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = SimNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print(f"sim_node: invalid parameters: {error}", flush=True)
        raise SystemExit(2) from None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
