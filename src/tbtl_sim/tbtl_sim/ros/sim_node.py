"""sim_node: the pybullet world as a ROS 2 node (thin: messages, parameters and time only).

Publishes ``arm_state`` (tbtl_msgs/ArmState, sensor-data QoS) every control tick of an episode and
at ``idle_rate`` Hz between episodes (zero velocity: the world is not stepped, the end-effector is
held), ``/clock`` in lockstep mode, and ``markers``
(visualization_msgs/MarkerArray) for RViz. Subscribes to ``ee_accel_cmd``
(geometry_msgs/AccelStamped, linear.x and linear.z in m/s^2, stamped with the ArmState stamp it
answers). Service ``reset_task`` (tbtl_msgs/ResetTask); action ``run_episode``
(tbtl_msgs/RunEpisode). All names are relative: the default namespace is ``/tbtl``. With the world
parameter ``arm`` = iiwa (a 7-joint arm carries the end-effector: :mod:`tbtl_sim.core.arm`) it also
publishes ``joint_states`` (sensor_msgs/JointState, with every ArmState), ``robot_description`` (the URDF as
std_msgs/String, transient local, as robot_state_publisher offers it) and the links in ``markers``. (The arm as a
joint-level robot under ros2_control's conventions is ``arm_node``.)

Modes:
* ``lockstep`` (learning): the world advances one tick only when the command stamped with the
  current tick's time has arrived (tick 0 waits up to ``arm_timeout``, later ticks
  ``watchdog_timeout``). Sim time (``/clock``) advances one control period per tick in an episode,
  so nodes with ``use_sim_time`` follow the ticks, and between episodes it follows the wall clock in
  whole control periods (published at ``idle_rate``), so the idle state is live. A tick's ArmState goes
  out first and its /clock (the same time) right after it: the policy answers by the state's stamp, so
  it starts while this node publishes the clock. The cost equals the in-process cost for the same task
  and weights.
* ``realtime`` (a live demo): ticks on the wall clock; each tick uses the latest command. An
  episode starts once the policy is armed: the start state is published every control period
  until a command answers it (at most ``arm_timeout`` s; else the episode ends at once with a fault).

Time base: every stamp the node writes (ArmState, markers, EpisodeResult) is sim time in lockstep
and the node's wall clock in realtime.

Watchdog: a command that does not arrive within ``watchdog_timeout`` (lockstep: wall time waited
for the tick's command; realtime: age of the latest command), or one that is not two finite
numbers, is counted as a timeout, and the end-effector is braked to rest for that tick (at most
``max_acceleration``). After ``max_consecutive_timeouts`` timeouts in a row the episode ends with
a fault. The rule is :class:`tbtl_sim.core.episode.EpisodeRecorder`'s, so the in-process runner
applies it alike. In lockstep a command that arrives too late is the machine's doing, not the
policy's: the result counts those ticks in ``late_commands`` (the learner's ROS evaluator runs such
an episode again).

Parameters: ``PARAMETERS`` (the world's are shared with the learner node:
:mod:`tbtl_sim.ros.parameters`), validated by :func:`sim_config` at start-up and on every change.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.action import ActionServer, CancelResponse
from rclpy.callback_groups import CallbackGroup, MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from tbtl_common.ros.lifecycle import run_node
from tbtl_common.ros.parameters import check_ranges, declare, double, integer, text
from tbtl_msgs.action import RunEpisode
from tbtl_msgs.msg import ArmState
from tbtl_msgs.srv import ResetTask
from tbtl_sim.core.episode import MAX_CONSECUTIVE_MISSING, EpisodeRecorder, tick_count
from tbtl_sim.core.families import ALL_FAMILIES
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION, TaskVariant, source_variants
from tbtl_sim.core.worlds import make_world
from tbtl_sim.ros.messages import FRAME_ID, scene_markers, stamp, stamp_ns, to_result_message, variant_of
from tbtl_sim.ros.parameters import WORLD_PARAMETERS, physics_config

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
MARKER_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RESULT_TIMEOUT = 60  # s: how long a finished episode's result is kept for its client
STATE_RESEND_PERIOD = 0.05  # s (wall): lockstep re-publishes a tick's state while waiting (sensor QoS may drop)


@dataclass(frozen=True)
class SimNodeConfig:
    """The sim node's parameters (see ``PARAMETERS``), validated by :func:`sim_config`."""

    family: str
    task: TaskVariant  # the initial task
    mode: str
    physics: PhysicsConfig
    episode_duration: float
    watchdog_timeout: float
    max_consecutive_timeouts: int
    feedback_every: int
    marker_every: int
    idle_rate: float
    arm_timeout: float


PARAMETERS = {
    **WORLD_PARAMETERS,
    "family": text("skill family of the initial task: reach | throw | bic | cast | strike", "reach"),
    "task_parameters": (Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
        description="initial task's parameter values in the family's order (SI units); not set = the family's "
                    "first source variant", read_only=True, type=ParameterType.PARAMETER_DOUBLE_ARRAY)),
    "mode": text("lockstep (advance a tick when its command arrived; publishes /clock) | realtime (wall clock)",
                 "lockstep"),
    "episode_duration": double("s, episode length T when a RunEpisode goal gives 0", EPISODE_DURATION, 0.01, 600.0),
    "watchdog_timeout": double(
        "s (wall), lockstep: how long to wait for a tick's command; realtime: the oldest command still used",
        0.5, 0.001, 60.0, read_only=False),
    "max_consecutive_timeouts": integer("ticks in a row without a valid command after which the episode ends "
                                        "with a fault", MAX_CONSECUTIVE_MISSING, 1, 1_000_000, read_only=False),
    "feedback_every": integer("ticks between RunEpisode feedback messages", 12, 1, 1_000_000, read_only=False),
    "marker_every": integer("ticks between scene markers while someone subscribes (0 = never)", 4, 0, 1_000_000,
                            read_only=False),
    "idle_rate": double("Hz (wall), arm_state rate between episodes", 10.0, 0.1, 1000.0),
    "arm_timeout": double("s (wall), how long an episode waits for the policy's first command (the policy is "
                          "armed when it answers the start state; lockstep: tick 0's command)", 5.0, 0.01, 600.0),
}
MUTABLE = {name for name, (_, descriptor) in PARAMETERS.items() if not descriptor.read_only}


def sim_config(values: dict) -> SimNodeConfig:
    """The typed config of the parameter values; ``ValueError`` naming a bad one. Called at start-up and
    on every parameter change, so both refuse the same values."""
    mode = values["mode"]
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"parameter mode must be lockstep or realtime, got {mode!r}")
    family = values["family"]
    if family not in ALL_FAMILIES:
        raise ValueError(f"parameter family must be one of {ALL_FAMILIES}, got {family!r}")
    task = values["task_parameters"]
    task = source_variants(family, 1)[0] if task is None else TaskVariant(family, tuple(task))
    check_ranges(values, PARAMETERS)
    return SimNodeConfig(family, task, mode, physics_config(values), float(values["episode_duration"]),
                         float(values["watchdog_timeout"]), int(values["max_consecutive_timeouts"]),
                         int(values["feedback_every"]), int(values["marker_every"]), float(values["idle_rate"]),
                         float(values["arm_timeout"]))


class EpisodeThreadGroup(CallbackGroup):
    """A callback group no executor runs: its entities are served by the episode thread itself."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class SimNode(Node):
    """The simulator node; see the module docstring."""

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_node", namespace="/tbtl", **kwargs)
        self._values = declare(self, PARAMETERS)
        self.config = sim_config(self._values)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.world = make_world(self.config.physics)
        self.variant = self.config.task
        self.world.reset(self.variant.scene())
        self._period_ns = int(round(1e9 / self.config.physics.control_rate))
        self._sim_ns = 0  # lockstep: sim time (the stamps and /clock)
        self._sim_wall = time.monotonic()  # lockstep: wall time when sim time last advanced
        self._clock_lock = threading.Lock()  # one writer of sim time at a time (episode ticks, idle timer)
        self._episode_id = 0
        self._busy = threading.Lock()  # held while an episode runs
        self._stopping = threading.Event()  # set when the node stops: no episode starts, a running one ends
        self._expected_stamp = -1
        self._command: np.ndarray | None = None
        self._latest_command: tuple[np.ndarray, float] | None = None  # (accel, wall time received)

        self.state_pub = self.create_publisher(ArmState, "arm_state", qos_profile_sensor_data)
        self.marker_pub = self.create_publisher(MarkerArray, "markers", MARKER_QOS)
        # An articulated arm (parameter arm) also reports its joints, with every ArmState, and its URDF.
        self.joint_pub = (self.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
                          if self.config.physics.arm != "ideal" else None)
        if self.joint_pub is not None:
            self._description_pub = self.create_publisher(String, "robot_description", DESCRIPTION_QOS)
            self._description_pub.publish(String(data=self.world.robot_description))
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS) if self.config.mode == "lockstep" else None
        # The command path bypasses the executor: the episode thread waits on this subscription and
        # takes its messages itself (no thread hand-off on the hot path; rclpy's wait_for_message does the same).
        self._command_sub = self.create_subscription(AccelStamped, "ee_accel_cmd", self._on_command, COMMAND_QOS,
                                                     callback_group=EpisodeThreadGroup())
        self._command_wait = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self.context.handle)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(ResetTask, "reset_task", self._on_reset_task, callback_group=services)
        self.create_timer(1.0 / self.config.idle_rate, self._on_idle_timer, callback_group=services)
        self._action = ActionServer(
            self, RunEpisode, "run_episode", execute_callback=self._execute_episode,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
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
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in MUTABLE}  # rclpy refuses read-only ones itself
        try:
            config = sim_config({**self._values, **changes})
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._values.update(changes)
        self.config = config
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------------- callbacks
    def _on_reset_task(self, request: ResetTask.Request, response: ResetTask.Response):
        variant, problem = variant_of(request.task)
        if variant is None:
            response.success, response.message = False, problem
            self.get_logger().warning(f"reset_task rejected: {problem}")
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

    def _goal_problem(self, goal: RunEpisode.Goal) -> str:
        """Why a RunEpisode goal cannot run ("" if it can)."""
        if self._stopping.is_set():
            return "sim node stopping"
        try:
            tick_count(goal.duration or self.config.episode_duration, self.config.physics.control_period)
        except ValueError as error:
            return f"invalid goal: {error}"
        return ""

    def _on_idle_timer(self) -> None:
        """Between episodes: the state at a live stamp (lockstep: sim time follows the wall clock in whole
        control periods, /clock with it) with zero velocity, as the world is not stepped: the end-effector
        is held where the last episode left it."""
        with self._clock_lock:
            if self._busy.locked():
                return
            if self.clock_pub is not None:
                periods = int((time.monotonic() - self._sim_wall) * 1e9 // self._period_ns)
                if self._advance_sim_time(periods, idle=True):
                    self._publish_clock()
            self._publish_state(in_episode=False, tick=0, episode_time=0.0, now_ns=self._now_ns(), held=True)
        self._publish_markers()

    # ------------------------------------------------------------------------- episodes
    def _execute_episode(self, goal_handle) -> RunEpisode.Result:
        """Every goal is accepted; one that cannot run is aborted at once with the reason in
        ``result.fault`` (a rejected goal could not tell its client why)."""
        result = RunEpisode.Result()
        problem = self._goal_problem(goal_handle.request)
        if not problem and not self._busy.acquire(blocking=False):
            problem = "an episode is already running"
        if problem:
            self.get_logger().warning(f"run_episode aborted: {problem}")
            goal_handle.abort()
            result.result.fault = problem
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
        duration = goal_handle.request.duration or self.config.episode_duration  # validated by _goal_problem
        physics = self.config.physics
        self._episode_id += 1
        recorder = EpisodeRecorder(self.world, self.variant, duration, self.config.max_consecutive_timeouts)
        feedback = RunEpisode.Feedback(ticks_total=recorder.ticks)
        fault = ""
        lockstep = self.config.mode == "lockstep"
        if not lockstep and not self._arm_policy():
            fault = "sim node stopping" if self._stopping.is_set() else (
                f"policy not armed: no command answered the start state within {self.config.arm_timeout:g} s; "
                "no tick was run")
            self.get_logger().error(fault)
        next_wall = time.monotonic()
        late = 0  # lockstep: ticks whose command did not arrive within watchdog_timeout
        while not recorder.done and not fault:
            if goal_handle.is_cancel_requested:
                fault = "canceled"
                break
            if self._stopping.is_set():
                fault = "sim node stopping"
                break
            k = recorder.tick
            if lockstep:
                command = self._lockstep_command(k, recorder.times[k])
                late += command is None and not self._stopping.is_set()
            else:
                self._publish_tick(k, recorder.times[k])
                next_wall += physics.control_period
                self._take_commands(0.0)  # a tick running late still reads the commands that arrived
                while (remaining := next_wall - time.monotonic()) > 0.0:
                    self._take_commands(remaining)
                command = self._fresh_latest_command()
            recorder.step(command)
            if recorder.lost_policy:
                ended = recorder.end_for_lost_policy(
                    lambda: self._publish_tick(recorder.tick, recorder.times[recorder.tick]))
                fault = f"policy not responding (watchdog {self.config.watchdog_timeout:g} s): {ended}"
                self.get_logger().error(fault)
                break
            if recorder.tick % self.config.feedback_every == 0:
                feedback.tick, feedback.episode_time = recorder.tick, float(recorder.times[recorder.tick])
                goal_handle.publish_feedback(feedback)
            if self.config.marker_every and recorder.tick % self.config.marker_every == 0:
                self._publish_markers()
        return self._end_episode(goal_handle, result, recorder, fault, late)

    def _end_episode(self, goal_handle, result: RunEpisode.Result, recorder, fault: str, late: int) -> RunEpisode.Result:
        """The state after the last tick, then the score; the goal ends by how the episode did."""
        self._publish_tick(recorder.tick, recorder.times[recorder.tick], in_episode=False)
        episode = recorder.finish(fault)
        result.result = to_result_message(episode.result, stamp(self._now_ns()))
        result.result.late_commands = late
        if late:
            self.get_logger().warn(f"lockstep: {late} of {episode.result.ticks} ticks got no command within "
                                   f"watchdog_timeout {self.config.watchdog_timeout:g} s; the episode was braked there")
        result.accepted_task = True
        if fault == "canceled":
            goal_handle.canceled()
        elif fault:
            goal_handle.abort()
        else:
            goal_handle.succeed()
        return result

    def _now_ns(self) -> int:
        """The time base of every stamp this node writes: sim time in lockstep, the wall clock in realtime."""
        return self._sim_ns if self.clock_pub is not None else self.get_clock().now().nanoseconds

    def _advance_sim_time(self, periods: int, idle: bool = False) -> bool:
        """Lockstep: sim time forward by whole control periods (caller holds _clock_lock); whether it moved."""
        if periods <= 0:
            return False
        self._sim_ns += periods * self._period_ns
        # Between episodes sim time keeps pace with the wall clock (the remainder carries over);
        # after a tick it restarts from now.
        self._sim_wall = (self._sim_wall + periods * self._period_ns / 1e9 if idle else time.monotonic())
        return True

    def _publish_tick(self, k: int, episode_time: float, in_episode: bool = True) -> int:
        """Publish the state of tick k (lockstep: sim time one tick on, the state stamped with it, then
        /clock at the same time: the policy answers the state while this node publishes the clock);
        return its stamp (ns)."""
        with self._clock_lock:
            if self.clock_pub is not None:
                self._advance_sim_time(1)
            now = self._now_ns()
            self._expected_stamp = now
            self._command = None
            self._publish_state(in_episode, k, float(episode_time), now)
            if self.clock_pub is not None:
                self._publish_clock()
        return now

    def _publish_clock(self) -> None:
        """Lockstep: /clock at the current sim time (caller holds _clock_lock), unless no node subscribes to it (a
        worker pair's policy reads only the states' stamps; the publish cost the pair about 0.04 of a core). A
        subscriber gets the clock from its first tick on, as it would from a publish it was matched to."""
        if self.clock_pub.get_subscription_count():
            self.clock_pub.publish(Clock(clock=stamp(self._sim_ns)))

    def _lockstep_command(self, k: int, episode_time: float) -> np.ndarray | None:
        """Publish tick k and wait (wall time) for the command stamped with it: ``watchdog_timeout``, and
        ``arm_timeout`` for tick 0 (right after start-up the policy may not yet have discovered the state)."""
        now = self._publish_tick(k, episode_time)
        start = time.monotonic()
        deadline = start + (self.config.arm_timeout if k == 0 else self.config.watchdog_timeout)
        resend = start + STATE_RESEND_PERIOD
        while self._command is None:
            current = time.monotonic()
            if current >= deadline or self._stopping.is_set():
                return None
            if current >= resend:
                self._publish_state(True, k, float(episode_time), now)  # sensor-data QoS may drop a state
                resend = current + STATE_RESEND_PERIOD
            self._take_commands(min(deadline, resend) - current)
        return self._command

    def _arm_policy(self) -> bool:
        """Realtime: publish the start state every control period until a command answers it (the policy
        is armed, as a real controller is activated before motion) or ``arm_timeout`` passes."""
        self._latest_command = None
        period = self.config.physics.control_period
        deadline = time.monotonic() + self.config.arm_timeout
        while self._latest_command is None:
            if time.monotonic() >= deadline or self._stopping.is_set():
                return False
            self._publish_tick(0, 0.0)
            until = min(time.monotonic() + period, deadline)
            while self._latest_command is None and (remaining := until - time.monotonic()) > 0.0:
                self._take_commands(remaining)
        return True

    def _take_commands(self, timeout: float) -> None:
        """Episode thread: wait up to ``timeout`` s for ee_accel_cmd messages and handle each that arrived."""
        sub = self._command_sub
        with sub.handle:
            self._command_wait.clear_entities()
            self._command_wait.add_subscription(sub.handle)
            self._command_wait.wait(max(int(timeout * 1e9), 0))
            if not self._command_wait.get_ready_entities("subscription"):
                return
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                self._on_command(taken[0])

    def _fresh_latest_command(self) -> np.ndarray | None:
        latest = self._latest_command
        if latest is None or time.monotonic() - latest[1] > self.config.watchdog_timeout:
            return None
        return latest[0]

    def stop_episodes(self, timeout: float = 5.0) -> bool:
        """End a running episode at its next tick (its goal is aborted: "sim node stopping") and wait for it;
        whether one was running."""
        self._stopping.set()
        was_running = self._busy.locked()
        if self._busy.acquire(timeout=timeout):
            self._busy.release()
        return was_running

    def destroy_node(self) -> None:
        self.stop_episodes()
        self.world.close()
        super().destroy_node()

    # ------------------------------------------------------------------------- publishing
    def _publish_state(self, in_episode: bool, tick: int, episode_time: float, now_ns: int, held: bool = False) -> None:
        msg = ArmState()
        msg.header.stamp = stamp(now_ns)
        msg.header.frame_id = FRAME_ID
        msg.episode_time = episode_time
        msg.tick = tick
        msg.episode_id = self._episode_id
        msg.in_episode = in_episode
        msg.position = self.world.ee_position.tolist()
        msg.velocity = [0.0, 0.0] if held else self.world.ee_velocity.tolist()
        self.state_pub.publish(msg)
        if self.joint_pub is not None:
            w = self.world
            self.joint_pub.publish(JointState(header=msg.header, name=w.joint_names, position=w.joint_positions.tolist(),
                                              velocity=[0.0] * len(w.joint_names) if held else w.joint_velocities.tolist(),
                                              effort=w.joint_efforts.tolist()))

    def _publish_markers(self) -> None:
        if self.marker_pub.get_subscription_count() == 0:
            return
        w = self.world
        self.marker_pub.publish(scene_markers(self.variant, w.ee_position, w.ball_position, w.string_stretch,
                                              stamp(self._now_ns()),
                                              w.link_positions() if self.joint_pub is not None else None))


def main(args=None) -> None:
    """Run the node until SIGINT or SIGTERM, then stop in order: the running episode ends (its goal
    aborted with the reason), the executor's threads finish, the node and its pybullet world go, then
    rclpy (:func:`tbtl_common.ros.lifecycle.run_node`)."""
    run_node("sim_node", SimNode, lambda _node: MultiThreadedExecutor(num_threads=4), SimNode.stop_episodes, args)


if __name__ == "__main__":
    main()
