#!/usr/bin/env python3
"""Benchmark of the ROS path, measured side by side in one run (the machines are noisy).

1. Lockstep episodes per second over ROS (sim_node + policy_node, default rates, 600 ticks),
   with the policy node on each of its executors (``executor``: events, single_threaded), the
   runs alternating, next to the bare DDS round-trip bound for the same number of steps: an echo
   process that answers each ArmState (sensor-data QoS) with an AccelStamped (reliable), driven
   the way the sim node drives its ticks, the echo spun by each executor too. Also the in-process
   rate of the same episode.
2. Scaling over ROS worker namespaces: the same batch of episodes through the RosEvaluator on one
   sim+policy pair and on two (/w0, /w1).
3. The policy node's period jitter (on each executor) at fixed rates on the wall clock (default 100 and 500 Hz): a
   fake arm process publishes ArmState at 1 kHz, and the intervals between commands are measured
   where they are received, in a process that does nothing else (so DDS delivery jitter is
   included: an upper bound on the node's own jitter).

Run: ``. scripts/setup.sh && python scripts/bench_ros.py [--episodes N] [--repeats R] [--jitter-seconds S]``.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import AccelStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.ros.commander import EpisodeCommander, init_context
from tbtl_learner.ros.processes import NodeProcess
from tbtl_msgs.msg import ArmState
from tbtl_policy.ros.policy_node import EXECUTORS
from tbtl_sim.core.physics import ArmWorld
from tbtl_sim.core.tasks import source_variants

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ECHO = """
import sys
import rclpy
from geometry_msgs.msg import AccelStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from tbtl_msgs.msg import ArmState
rclpy.init()
node = rclpy.create_node("dds_echo")
pub = node.create_publisher(AccelStamped, "/bench/cmd", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
def answer(state):
    cmd = AccelStamped()
    cmd.header.stamp = state.header.stamp
    pub.publish(cmd)
node.create_subscription(ArmState, "/bench/state", answer, qos_profile_sensor_data)
executor = EventsExecutor() if sys.argv[1] == "events" else SingleThreadedExecutor()
executor.add_node(node)
try:
    while True:
        executor.spin_once(timeout_sec=0.05)
except KeyboardInterrupt:
    pass
"""


FAKE_ARM = """
import sys, time
import rclpy
from rclpy.qos import qos_profile_sensor_data
from tbtl_msgs.msg import ArmState
rclpy.init()
node = rclpy.create_node("bench_fake_arm")
pub = node.create_publisher(ArmState, sys.argv[1] + "/arm_state", qos_profile_sensor_data)
k, next_state = 0, time.perf_counter()
try:
    while True:
        if next_state - time.perf_counter() > 0.0003:
            time.sleep(next_state - time.perf_counter() - 0.0003)
        while time.perf_counter() < next_state:
            pass
        state = ArmState(in_episode=True, tick=k, episode_time=(k % 4900) / 1000.0)
        state.header.stamp = node.get_clock().now().to_msg()
        pub.publish(state)
        k += 1
        next_state += 0.001
except KeyboardInterrupt:
    pass
"""


def spawn(argv: list[str], env: dict, log: Path | None = None) -> NodeProcess:
    return NodeProcess(argv, log, env)


def ros_setup(domain: int) -> tuple[dict, object, object, np.ndarray]:
    """The benchmarks' DDS domain (localhost only) in this process and its children's environment, its
    rclpy context, and the ball-in-cup variant they run with its imitation policy."""
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    os.environ.update(env)
    context = init_context(domain)
    variant = source_variants("bic", 1)[0]
    with ArmWorld() as world:
        weights = imitation_policy(variant, world)
    return env, context, variant, weights


def stop(procs: list[NodeProcess]) -> None:
    for p in procs:
        p.send(signal.SIGINT)
    for p in procs:
        p.stop()


def lockstep_rate(env: dict, context, variant, weights: np.ndarray, episodes: int, executor: str
                  ) -> tuple[float, set[float]]:
    """Lockstep episodes/s over ROS (sim_node + policy_node on ``executor``) and the episodes' costs."""
    nodes = [spawn([sys.executable, "-m", "tbtl_sim.ros.sim_node", "--ros-args", "-p", "family:=bic"], env),
             spawn([sys.executable, "-m", "tbtl_policy.ros.policy_node", "--ros-args", "-p", "use_sim_time:=true",
                    "-p", f"executor:={executor}"], env)]
    commander = EpisodeCommander(context=context)
    try:
        commander.wait_for_servers(30.0)
        commander.run(variant, weights)  # warm-up
        t = time.perf_counter()
        costs = {commander.run(variant, weights).cost for _ in range(episodes)}
        return episodes / (time.perf_counter() - t), costs
    finally:
        commander.close()
        stop(nodes)


def round_trip_bound(context, steps: int, repeats: int) -> float:
    """Seconds per `steps` bare state->command round trips (median over `repeats`)."""
    node = rclpy.create_node("bench_driver", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    pub = node.create_publisher(ArmState, "/bench/state", qos_profile_sensor_data)
    got = {"stamp": None}
    node.create_subscription(AccelStamped, "/bench/cmd", lambda m: got.__setitem__("stamp", m.header.stamp.nanosec),
                             RELIABLE)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 or node.count_publishers("/bench/cmd") == 0:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise SystemExit("echo process not discovered")
    time.sleep(0.5)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(steps):
            state = ArmState(tick=k)
            state.header.stamp.nanosec = k + 1
            got["stamp"] = None
            pub.publish(state)
            resend = time.monotonic() + 0.05
            while got["stamp"] != k + 1:
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > resend:
                    pub.publish(state)
                    resend = time.monotonic() + 0.05
        times.append(time.perf_counter() - start)
    node.destroy_node()
    return float(np.median(times))


def jitter(env: dict, context, seconds: float, rate: float, weights: np.ndarray, executor: str) -> dict:
    namespace = f"/jitter{int(rate)}_{executor}"
    log = Path(tempfile.mkdtemp()) / "policy_node.log"
    policy = spawn([sys.executable, "-m", "tbtl_policy.ros.policy_node", "--ros-args", "-p", f"control_rate:={rate}",
                    "-p", f"executor:={executor}",
                    "-r", f"__ns:={namespace}"], env, log)
    arm = spawn([sys.executable, "-c", FAKE_ARM, namespace], env)
    node = rclpy.create_node("bench_receiver", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    arrivals: list[float] = []
    node.create_subscription(AccelStamped, f"{namespace}/ee_accel_cmd", lambda _: arrivals.append(time.perf_counter()),
                             RELIABLE)
    commander = EpisodeCommander(namespace, node_name="bench_jitter_commander", context=context,
                                 control_period=1.0 / rate)
    try:
        if not commander._set_policy.wait_for_service(timeout_sec=20.0):
            raise SystemExit("policy node not discovered")
        commander.set_policy(weights)
        # The window starts at the first command: on a slow machine the fake arm, the policy and this
        # receiver can take seconds to discover each other (a 3 s window once met 1 command in 12-18).
        waited = time.perf_counter()
        while not arrivals and time.perf_counter() - waited < 20.0:
            executor.spin_once(timeout_sec=0.1)
        start = time.perf_counter()
        while arrivals and time.perf_counter() - start < seconds + 1.0:
            executor.spin_once(timeout_sec=0.1)
    finally:
        commander.close()
        node.destroy_node()
        stop([arm, policy])
    own = next((line.split("rate loop: ", 1)[1].strip() for line in policy.log().splitlines() if "rate loop:" in line),
               "not logged")
    intervals = np.diff(np.array(arrivals[int(rate):]))  # skip the first second
    if len(intervals) < 2:  # the receiver and the node did not meet (discovery); say so, do not crash the bench
        print(f"[bench] jitter in {namespace}: only {len(arrivals)} commands received; no statistics",
              flush=True)
        intervals = np.full(2, np.nan)
    deviation = np.abs(intervals - 1.0 / rate)
    return {
        "node_own": own, "commands": len(arrivals), "period_ms_p50": 1e3 * float(np.median(intervals)),
        "deviation_ms_p50": 1e3 * float(np.percentile(deviation, 50)),
        "deviation_ms_p99": 1e3 * float(np.percentile(deviation, 99)),
        "deviation_ms_max": 1e3 * float(deviation.max()),
    }


def worker_scaling(env: dict, context, variant, weights: np.ndarray, episodes: int) -> dict:
    """Episodes/s of the RosEvaluator on one pair (/w0) and on two (/w0, /w1), same batch."""
    from tbtl_learner.core.evaluation import RolloutJob
    from tbtl_learner.ros.ros_evaluator import RosEvaluator

    nodes = []
    for ns in ("/w0", "/w1"):
        remap = ["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]
        nodes.append(spawn([sys.executable, "-m", "tbtl_sim.ros.sim_node", "--ros-args", *remap], env))
        nodes.append(spawn([sys.executable, "-m", "tbtl_policy.ros.policy_node", "--ros-args", *remap,
                            "-p", "use_sim_time:=true"], env))
    rates = {}
    try:
        for pairs in (["/w0"], ["/w0", "/w1"]):
            evaluator = RosEvaluator(pairs, context=context, server_timeout=30.0)
            try:
                evaluator.evaluate([RolloutJob(variant, weights)] * len(pairs))  # warm-up
                t = time.perf_counter()
                evaluator.evaluate([RolloutJob(variant, weights)] * episodes)
                rates[len(pairs)] = episodes / (time.perf_counter() - t)
            finally:
                evaluator.close()
    finally:
        stop(nodes)
    return rates


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3, help="lockstep and bound runs per executor, alternating")
    parser.add_argument("--jitter-seconds", type=float, default=10.0)
    parser.add_argument("--jitter-rates", type=float, nargs="+", default=[100.0, 500.0])
    parser.add_argument("--domain", type=int, default=90 + os.getpid() % 10)
    args = parser.parse_args()
    env, context, variant, weights = ros_setup(args.domain)
    steps = 600

    rollout = InProcessRollout()
    t = time.perf_counter()
    for _ in range(args.episodes):
        rollout(variant, weights)
    in_process = args.episodes / (time.perf_counter() - t)

    over_ros: dict[str, list[float]] = {name: [] for name in EXECUTORS}
    bounds: dict[str, list[float]] = {name: [] for name in EXECUTORS}
    costs = set()
    for repeat in range(args.repeats):
        for name in EXECUTORS:
            print(f"[bench] lockstep over ROS, policy node executor {name} (repeat {repeat + 1}/{args.repeats}): "
                  f"{args.episodes} bic episodes of {steps} ticks", flush=True)
            rate, episode_costs = lockstep_rate(env, context, variant, weights, args.episodes, name)
            over_ros[name].append(rate)
            costs |= episode_costs
            print(f"[bench] bare DDS round trips, echo executor {name}: {steps} per 'episode'", flush=True)
            echo = spawn([sys.executable, "-c", ECHO, name], env)
            try:
                bounds[name].append(1.0 / round_trip_bound(context, steps, max(3, args.episodes // 2)))
            finally:
                stop([echo])
    assert len(costs) == 1, "lockstep episodes must be deterministic, and equal on every executor"

    print(f"[bench] ROS worker namespaces: {2 * args.episodes} episodes on 1 and on 2 pairs", flush=True)
    scaling = worker_scaling(env, context, variant, weights, 2 * args.episodes)

    jitters = {}
    for rate in args.jitter_rates:
        for name in EXECUTORS:
            print(f"[bench] policy node ({name}) jitter at {rate:g} Hz on wall time for {args.jitter_seconds:g} s",
                  flush=True)
            jitters[(rate, name)] = jitter(env, context, args.jitter_seconds, rate, weights, name)
    rclpy.try_shutdown(context=context)

    print("\n== ROS lockstep throughput (medians over the repeats; each repeat ran every executor in turn) ==")
    print(f"in-process:                 {in_process:7.1f} episodes/s")
    bound = max(float(np.median(b)) for b in bounds.values())
    for name in EXECUTORS:
        rate, own_bound = float(np.median(over_ros[name])), float(np.median(bounds[name]))
        print(f"policy node {name + ':':17s} {rate:7.2f} episodes/s  ({1e3 / (rate * steps):.3f} ms per tick; "
              f"runs {', '.join(f'{r:.2f}' for r in over_ros[name])})")
        print(f"  bare DDS bound, echo {name + ':':17s} {own_bound:7.2f} episodes/s  "
              f"({1e3 / (own_bound * steps):.3f} ms per tick); ratio {rate / own_bound:.2f}, "
              f"to the faster bound {rate / bound:.2f}")
    fast, slow = (float(np.median(over_ros[name])) for name in EXECUTORS)
    print(f"{EXECUTORS[0]} / {EXECUTORS[1]}: {fast / slow:.2f}x")
    print("\n== ROS worker namespaces (RosEvaluator) ==")
    print(f"1 pair: {scaling[1]:.2f} episodes/s, 2 pairs: {scaling[2]:.2f} episodes/s, scaling {scaling[2] / scaling[1]:.2f}x")
    for (rate, name), j in jitters.items():
        print(f"\n== policy node ({name}) period at {rate:g} Hz, wall clock ==")
        print(f"the node's own rate loop (its log): {j['node_own']}")
        print(f"commands received: {j['commands']}, median period {j['period_ms_p50']:.3f} ms")
        print(f"at the receiver, |period - {1e3 / rate:g} ms|: p50 {j['deviation_ms_p50']:.3f} ms, "
              f"p99 {j['deviation_ms_p99']:.3f} ms, max {j['deviation_ms_max']:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
