"""policy_node: runs the RBF+PD policy network (paper Eqs. 1-4) at a fixed rate on the node clock.

Subscribes to ``arm_state`` (tbtl_msgs/ArmState, sensor-data QoS) and publishes ``ee_accel_cmd``
(geometry_msgs/AccelStamped, linear.x / linear.z in m/s^2, header.stamp = the stamp of the state
it answers). Service ``set_policy`` (tbtl_msgs/SetPolicy) loads validated weights. Names are
relative; the default namespace is ``/tbtl``.

Timing: with ``use_sim_time`` (the lockstep simulator) time advances only by the simulator's
ticks, and each tick's state is answered exactly once, as soon as it arrives (one wake-up per
tick; an earlier design waited for a timer on ``/clock`` as well, three wake-ups per tick). With
``lockstep`` the node answers so on wall time too, and then subscribes to no ``/clock``: what a
lockstep driver's policy needs is only each state's stamp (``scripts/ros_workers.sh`` runs its
policies so; rclpy's clock subscription cost a lockstep pair about 0.07 of a core). On
wall time without ``lockstep`` (a real arm, or the realtime simulator) a rate thread marks a tick as due every
``1 / control_rate`` s on the monotonic clock (it sleeps until shortly before the tick and spins
the last ``spin_margin`` s, which keeps the period jitter to tens of microseconds; the node logs
its period statistics when it stops) and the command for a due tick is computed from the newest
state that arrived at most ``max_state_age`` s before the tick, by this node's clock: a state is judged by
how old it is when it arrives, never by comparing its stamp with this node's clock, so a driver on another
machine whose clock is offset by any amount is answered as one on this machine (the command still carries
the state's own stamp). The policy's time input is ``ArmState.episode_time``.

Executor (parameter ``executor``): rclpy's EventsExecutor by default, spun by the node's main thread
(:mod:`tbtl_common.ros.lifecycle`), or the SingleThreadedExecutor; ``scripts/bench_ros.py``
measures both side by side: with the first the lockstep is faster and the wall-clock rate loop
steadier (docs/journal.md, "Benchmarks").

Command-path safety: no command is ever published without valid weights or outside an episode;
a non-finite action is dropped (and logged); the action is clamped to ``max_acceleration``.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from tbtl_common.ros.lifecycle import run_node
from tbtl_common.ros.parameters import double, text, typed
from tbtl_msgs.msg import ArmState
from tbtl_msgs.srv import SetPolicy
from tbtl_policy.core.network import RbfPdPolicy, validate_weights, weights_from_message_fields

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
MESSAGE_FIELDS = ("basis_count", "actuator_count", "theta", "psi", "basis_first_centre", "basis_last_centre",
                  "basis_width", "control_period")


@dataclass(frozen=True)
class PolicyNodeConfig:
    """The policy node's parameters (see ``PARAMETERS``; all read-only), validated by :func:`policy_config`."""

    control_rate: float  # Hz
    max_acceleration: float  # m/s^2
    weights: np.ndarray | None  # W (28 x 2) from weights_file, or None
    spin_margin: float  # s
    executor: str = "events"  # EXECUTORS
    max_state_age: float = 0.0125  # s, wall clock: the newest state is answered if it arrived within this
    lockstep: bool = False  # answer each state on arrival, with no rate loop (always so on sim time)

    @property
    def control_period(self) -> float:
        return 1.0 / self.control_rate


def policy_config(values: dict) -> PolicyNodeConfig:
    """The typed config of the parameter values (the weights file loaded); ``ValueError`` naming a bad one."""
    rate = float(values["control_rate"])
    if not (1.0 <= rate <= 2000.0):
        raise ValueError(f"control_rate must be in [1, 2000] Hz, got {rate}")
    executor = str(values["executor"])
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    weights = None
    if values["weights_file"]:
        weights = load_weights_file(values["weights_file"], int(values["weights_index"]))
    age = float(values["max_state_age"])
    if not (0.0 < age <= 1.0):
        raise ValueError(f"max_state_age must be in (0, 1] s, got {age}")
    return PolicyNodeConfig(rate, float(values["max_acceleration"]), weights, float(values["spin_margin"]), executor,
                            age, bool(values["lockstep"]))


EXECUTORS = ("events", "single_threaded")  # rclpy's EventsExecutor (experimental) | SingleThreadedExecutor


PARAMETERS = {
    "control_rate": double("Hz, rate of the control loop on the node clock (= 1 / PolicyWeights.control_period)",
                            120.0, 1.0, 2000.0),
    "max_acceleration": double("m/s^2, per-axis clamp of the published command", 40.0, 0.1, 1000.0),
    "weights_file": text("optional .npz to load at start: 'weights' of shape 28 x 2, or T x 28 x 2 (a learned "
                         "policies artifact; weights_index picks one)", ""),
    "spin_margin": double("s, wall clock: how long before a tick the rate thread stops sleeping and spins",
                           0.0005, 0.0, 0.01),
    "max_state_age": double("s, wall clock: a tick is answered from the newest state if it arrived at most this long "
                             "before the tick, by this node's clock (its stamp may come from any clock); default 1.5 "
                             "periods at 120 Hz, so a driver publishing at the control rate is answered every tick",
                             0.0125, 1e-4, 1.0),
    "executor": text("the rclpy executor: events (EventsExecutor, spun by the main thread; the faster lockstep and "
                     "the steadier rate loop, scripts/bench_ros.py) or single_threaded (SingleThreadedExecutor)",
                     "events"),
    "weights_index": typed(ParameterType.PARAMETER_INTEGER, "which policy of a T x 28 x 2 weights_file to run", 0),
    "lockstep": typed(ParameterType.PARAMETER_BOOL, "answer each state once, on arrival, with no rate loop (a driver "
                      "that waits for its command: sim_node in lockstep); on sim time (use_sim_time) always so, and "
                      "with it on wall time the node needs no /clock", False),
}


def load_weights_file(path: str, index: int = 0) -> np.ndarray:
    """W (28 x 2) from an .npz with 'weights' (28 x 2 or T x 28 x 2); ``ValueError`` saying what is wrong."""
    try:
        with np.load(path, allow_pickle=False) as data:
            weights = np.asarray(data["weights"], dtype=float)
    except FileNotFoundError:
        raise ValueError(f"weights_file {path} does not exist") from None
    except KeyError:
        raise ValueError(f"weights_file {path} has no 'weights' array") from None
    except Exception as error:  # noqa: BLE001 - npz/zip errors of many kinds
        raise ValueError(f"weights_file {path} is not a readable .npz: {error}") from None
    if weights.ndim == 3:
        if not 0 <= index < len(weights):
            raise ValueError(f"weights_index {index} is out of range for {len(weights)} policies in {path}")
        weights = weights[index]
    return validate_weights(weights)


class PolicyNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs) -> None:
        super().__init__("policy_node", namespace="/tbtl", **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        # Everything that can fail comes first: no thread is started and no process-wide state is
        # changed by a node that then refuses its parameters.
        self.config = policy_config({name: self.get_parameter(name).value for name in PARAMETERS})
        self.control_rate = self.config.control_rate
        self.control_period = self.config.control_period
        self.max_acceleration = self.config.max_acceleration
        self._lock = threading.Lock()
        self.policy: RbfPdPolicy | None = None
        if self.config.weights is not None:
            self.policy = RbfPdPolicy(self.config.weights, self.control_period)
        self._state: ArmState | None = None
        self._state_arrived_ns = 0  # this node's clock when the newest state arrived (wall clock)
        self._max_age_ns = int(round(self.config.max_state_age * 1e9))
        self._due_ns: int | None = None
        self._answered_ns = -1
        self.commands_published = 0
        self.commands_dropped = 0
        self.command_pub = self.create_publisher(AccelStamped, "ee_accel_cmd", COMMAND_QOS)
        self.create_subscription(ArmState, "arm_state", self._on_state, qos_profile_sensor_data)
        self.create_service(SetPolicy, "set_policy", self._on_set_policy)
        self._running = threading.Event()
        self._rate_thread: threading.Thread | None = None
        self._previous_switch_interval: float | None = None
        self.tick_times: deque[float] = deque(maxlen=1_000_000)  # wall clock: when each tick was marked due
        if not self._answers_each_state():
            # The executor thread (state callbacks) and the rate thread share the GIL: hand it over
            # within 0.1 ms rather than Python's default 5 ms, or a tick can wait for a callback.
            # Restored when the node is destroyed.
            self._previous_switch_interval = sys.getswitchinterval()
            sys.setswitchinterval(1e-4)
            self._running.set()
            self._rate_thread = threading.Thread(target=self._rate_loop, name="policy_rate", daemon=True)
            self._rate_thread.start()
        timing = "each state answered on arrival" if self._answers_each_state() else "a rate loop"
        self.get_logger().info(
            f"ready: {self.control_rate:g} Hz on the {'sim' if self._uses_sim_time() else 'wall'} clock, {timing}, "
            f"{'weights loaded' if self.policy else 'no weights yet (set_policy)'}"
        )

    def _uses_sim_time(self) -> bool:
        return bool(self.get_parameter("use_sim_time").value)

    def _answers_each_state(self) -> bool:
        """Lockstep (the parameter, or sim time): every state is a due tick; otherwise the rate thread marks ticks."""
        return self.config.lockstep or self._uses_sim_time()

    def _on_set_policy(self, request: SetPolicy.Request, response: SetPolicy.Response):
        msg = request.weights
        try:
            spec = weights_from_message_fields(**{name: getattr(msg, name) for name in MESSAGE_FIELDS})
            if abs(spec.control_period - self.control_period) > 1e-9:
                raise ValueError(
                    f"control_period {spec.control_period:.12g} s does not match this node's control_rate "
                    f"{self.control_rate:.12g} Hz (period {self.control_period:.12g} s)"
                )
            policy = RbfPdPolicy(spec.weights, spec.control_period, spec.basis)
        except ValueError as error:
            response.success, response.message = False, str(error)
            self.get_logger().warning(f"set_policy rejected: {error}")
            return response
        with self._lock:
            self.policy = policy
        response.success, response.message = True, "weights loaded"
        return response

    def _on_state(self, msg: ArmState) -> None:
        arrived = self.get_clock().now().nanoseconds
        with self._lock:
            self._state, self._state_arrived_ns = msg, arrived
            if self._rate_thread is None:  # lockstep: every new tick's state is due when it arrives
                self._due_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._answer()

    def _rate_loop(self) -> None:
        """Wall clock: mark a tick due every period (sleep, then spin the last ``spin_margin`` s)."""
        margin = float(self.get_parameter("spin_margin").value)
        next_tick = time.monotonic() + self.control_period
        while self._running.is_set():
            remaining = next_tick - time.monotonic()
            if remaining > margin:
                time.sleep(remaining - margin)
            while time.monotonic() < next_tick:
                pass
            self.tick_times.append(time.monotonic())
            with self._lock:
                self._due_ns = self.get_clock().now().nanoseconds
            self._answer()
            next_tick += self.control_period
            if time.monotonic() > next_tick:  # fell behind by a whole period: skip, do not burst
                next_tick = time.monotonic() + self.control_period

    def period_statistics(self) -> str:
        """The rate thread's own timing: |period - 1/control_rate| over the ticks so far (wall clock)."""
        if len(self.tick_times) < 3:
            return "rate loop: fewer than 3 ticks"
        deviation = np.abs(np.diff(np.array(self.tick_times)) - self.control_period) * 1e3
        return (f"rate loop: {len(self.tick_times)} ticks, |period - {1e3 * self.control_period:g} ms| "
                f"p50 {np.percentile(deviation, 50):.3f} ms, p99 {np.percentile(deviation, 99):.3f} ms, "
                f"max {deviation.max():.3f} ms")

    def stop_rate_loop(self) -> None:
        """Stop the wall-clock rate thread (no command is published after this) and log its statistics."""
        self._running.clear()
        if self._rate_thread is not None and self._rate_thread.is_alive():
            self._rate_thread.join(timeout=1.0)
            self.get_logger().info(self.period_statistics())

    def destroy_node(self) -> None:
        self.stop_rate_loop()
        if self._previous_switch_interval is not None:
            sys.setswitchinterval(self._previous_switch_interval)
            self._previous_switch_interval = None
        super().destroy_node()

    def _answer(self) -> None:
        """Publish the command for the due tick once a fresh state for it is here (once per state)."""
        with self._lock:
            state, due, policy = self._state, self._due_ns, self.policy
            if state is None or due is None or policy is None or not state.in_episode:
                return
            state_ns = state.header.stamp.sec * 1_000_000_000 + state.header.stamp.nanosec
            stale = self._rate_thread is not None and self._state_arrived_ns < due - self._max_age_ns
            if state_ns == self._answered_ns or stale:  # answered already, or (wall clock) too old on arrival
                return
            self._answered_ns = state_ns
            self._due_ns = None
        # Python floats from here: on the hot path, a few numpy calls on two numbers cost more than the network.
        ax, az = policy.action_at(state.episode_time, np.asarray(state.position), np.asarray(state.velocity)).tolist()
        if not (math.isfinite(ax) and math.isfinite(az)):
            self.commands_dropped += 1
            self.get_logger().error(f"non-finite action {[ax, az]} at t = {state.episode_time:.3f} s dropped",
                                    throttle_duration_sec=1.0)
            return
        limit = self.max_acceleration
        cmd = AccelStamped()
        cmd.header.stamp = state.header.stamp
        cmd.header.frame_id = state.header.frame_id
        cmd.accel.linear.x = min(max(ax, -limit), limit)
        cmd.accel.linear.z = min(max(az, -limit), limit)
        self.command_pub.publish(cmd)
        self.commands_published += 1


def _executor(node: PolicyNode):
    return EventsExecutor() if node.config.executor == "events" else SingleThreadedExecutor()


def _stop(node: PolicyNode) -> bool:
    node.stop_rate_loop()  # no command is published after this
    return False


def main(args=None) -> None:
    """Run the node until SIGINT or SIGTERM, then stop in order: the rate thread, the executor, the node,
    then rclpy (:func:`tbtl_common.ros.lifecycle.run_node`)."""
    run_node("policy_node", PolicyNode, _executor, _stop, args)


if __name__ == "__main__":
    main()
