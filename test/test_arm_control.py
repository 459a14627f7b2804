"""The arm as ros2_control offers it, and the task-space controller node between it and the policy, over DDS.

arm_node (the simulated LBR iiwa: joint_states, <controller>/commands, robot_description) and controller_node run
as processes; this test plays the policy: it starts an episode, sends accelerations, and reads the task-plane state
and the joint commands."""

from __future__ import annotations

import re
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import AccelStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_support import command, new_domain_id, node_process, ros_env, spinning_node, wait_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from tbtl_learner.core.artifacts import load_contextual
from tbtl_learner.ros.commander import EpisodeCommander, call_service, init_context
from tbtl_msgs.msg import ArmState
from tbtl_policy.core.network import RbfPdPolicy
from tbtl_sim.core.arm import ArticulatedArmWorld
from tbtl_sim.core.episode import run_episode
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import target_variants

pytestmark = pytest.mark.ros
DT = 1.0 / 120.0
COMMANDS = "/tbtl/forward_velocity_controller/commands"


def accelerate(node, publisher, accel, seconds: float, until=None) -> None:
    """Publish ``accel`` at 120 Hz for ``seconds``, or, given ``until``, until it holds (``seconds`` its limit)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end and not (until and until()):
        msg = AccelStamped()
        msg.accel.linear.x, msg.accel.linear.z = accel
        msg.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(msg)
        time.sleep(DT)


def test_the_controller_drives_the_arm_through_ros2_control_interfaces_and_stops_it_on_bad_or_stale_input(tmp_path):
    domain = new_domain_id()
    arm = node_process([*command("arm_node", "tbtl_sim.ros.arm_node")], domain, tmp_path, "arm_node")
    controller = node_process([*command("controller_node", "tbtl_control.ros.controller_node"), "--ros-args", "-p",
                               "episode_duration:=120.0"], domain, tmp_path, "controller_node")  # outlasts a slow test
    context = init_context(domain)
    try:
        with spinning_node("policy_stand_in", context) as node:
            states: list[ArmState] = []
            commands: list[Float64MultiArray] = []
            joints: list[JointState] = []
            descriptions: list[String] = []
            node.create_subscription(ArmState, "/tbtl/arm_state", states.append, qos_profile_sensor_data)
            node.create_subscription(Float64MultiArray, COMMANDS, commands.append, 100)
            joint_sub = node.create_subscription(JointState, "/tbtl/joint_states", joints.append, 100)
            node.create_subscription(String, "/tbtl/robot_description", descriptions.append, QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            accel = node.create_publisher(AccelStamped, "/tbtl/ee_accel_cmd", 10)
            start = node.create_client(Trigger, "/tbtl/start_episode")
            assert start.wait_for_service(timeout_sec=30.0)
            wait_until(lambda: len(states) > 20 and len(commands) > 20, 30.0, "the controller's first states")
            # robot_description reaches a subscriber that joined after it was published (transient local)
            wait_until(lambda: descriptions, 10.0, "robot_description")
            assert "<robot" in descriptions[0].data and "lbr_iiwa_joint_7" in descriptions[0].data
            assert len(joints[-1].name) == 7 and len(joints[-1].effort) == 7
            node.destroy_subscription(joint_sub)  # read once: less for this process to keep up with
            # idle: no episode, zero velocity, the flange at home
            assert not states[-1].in_episode and np.all(np.array(commands[-1].data) == 0.0)
            assert np.abs(states[-1].position).max() < 0.01
            assert call_service(start, Trigger.Request(), 10.0).success
            count = len(commands)
            # 2 m/s^2 along x until the flange is 0.1 m on (0.3 s at best; the reference runs ahead of the
            # flange, and a loaded machine delays commands until the controller brakes on them as stale)
            accelerate(node, accel, (2.0, 0.0), 30.0, until=lambda: states[-1].position[0] > 0.1)
            time.sleep(0.2)
            moving = states[-1]
            assert moving.in_episode and 0.1 < moving.position[0] < 0.5 and abs(moving.position[1]) < 0.02, moving
            assert max(np.abs(c.data).max() for c in commands[count:]) > 0.1 and len(commands[-1].data) == 7
            # a command that is not two finite numbers: zero velocity (waited for: on a loaded machine this
            # process reads the commands late)
            def zero_after(since: int) -> bool:
                return len(commands) > since and np.all(np.array(commands[-1].data) == 0.0)

            count = len(commands)
            accelerate(node, accel, (float("nan"), 0.0), 0.1)
            wait_until(lambda: zero_after(count), 5.0, "zero velocity for a NaN command")
            # the policy falls silent mid-episode: zero velocity (after the command timeout, 0.05 s)
            accelerate(node, accel, (2.0, 0.0), 0.2)
            wait_until(lambda: np.abs(commands[-1].data).max() > 0.0, 5.0, "motion again")
            count = len(commands)
            wait_until(lambda: zero_after(count), 5.0, "zero velocity once the policy is silent")
            assert states[-1].in_episode  # stopped by the timeout, not by the episode's end
            # the robot falls silent: the controller publishes zero velocity at its rate
            arm.stop()
            count = len(commands)
            time.sleep(1.0)
            assert len(commands) - count > 20 and np.all(np.array(commands[-1].data) == 0.0)
    finally:
        rclpy.try_shutdown(context=context)
        controller.stop()
        arm.stop()


def test_the_arm_bringup_runs_a_policy_episode_on_the_simulated_arm_and_without_it_waits_for_a_driver(tmp_path):
    """scripts/arm_bringup.sh: with --sim true a policy (a reach to about (0.1, -0.05) m) runs one episode through
    the controller on the simulated arm and every node stops cleanly; with --sim false nothing plays the robot, and
    the controller waits for a driver's robot_description."""
    root = Path(__file__).resolve().parents[1]
    weights = np.zeros((28, 2))
    weights[:26, 0], weights[:26, 1], weights[26], weights[27] = 0.03, -0.01, 60.0, 15.0
    np.savez(tmp_path / "reach.npz", weights=weights)
    run = subprocess.run(["bash", str(root / "scripts" / "arm_bringup.sh"), "--weights", str(tmp_path / "reach.npz"),
                          "--episode", "--duration", "30"], env=ros_env(new_domain_id()), capture_output=True,
                         text=True, timeout=180)
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    episode = re.search(r"episode 1: \d+ ticks, [\d.]+ s; the flange from \(0\.0\d\d, -?0\.0\d\d\) to "
                        r"\((-?[\d.]+), (-?[\d.]+)\) m", out)
    assert episode, out
    assert 0.05 < float(episode[1]) < 0.15 and -0.1 < float(episode[2]) < 0.0, episode[0]
    assert "[arm_bringup] stopping" in out and "Traceback" not in out and "did not stop" not in out, out
    real = subprocess.run(["bash", str(root / "scripts" / "arm_bringup.sh"), "--sim", "false", "--duration", "8"],
                          env=ros_env(new_domain_id()), capture_output=True, text=True, timeout=120)
    out = real.stdout + real.stderr
    assert real.returncode == 0, out
    assert "controller_node]: waiting for robot_description" in out and "arm_node" not in out, out
    missing = subprocess.run(["bash", str(root / "scripts" / "arm_bringup.sh"), str(tmp_path / "none.yaml")],
                             env=ros_env(new_domain_id()), capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "none.yaml not found" in missing.stderr


def test_the_simulated_arm_takes_joint_velocities_by_hand_and_refuses_a_bad_command_with_a_log_line(tmp_path):
    """What `ros2 topic pub .../commands std_msgs/msg/Float64MultiArray` does to arm_node: seven velocities move the
    joints so; six, or a NaN, are refused (the node says why) and the arm holds (zero velocity)."""
    domain = new_domain_id()
    arm = node_process([*command("arm_node", "tbtl_sim.ros.arm_node")], domain, tmp_path, "arm_node")
    context = init_context(domain)
    try:
        with spinning_node("hand", context) as node:
            joints: list[JointState] = []
            node.create_subscription(JointState, "/tbtl/joint_states", joints.append, 100)
            commands = node.create_publisher(Float64MultiArray, COMMANDS, 10)
            wait_until(lambda: joints and commands.get_subscription_count() > 0, 30.0, "the arm's joint states")

            def drive(values, seconds: float = 0.5) -> None:
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    commands.publish(Float64MultiArray(data=list(values)))
                    time.sleep(DT)

            drive([0.3, 0, 0, 0, 0, 0, 0])
            wait_until(lambda: abs(joints[-1].velocity[0] - 0.3) < 0.01, 5.0, "axis 1 at 0.3 rad/s")
            assert max(abs(v) for v in joints[-1].velocity[1:]) < 0.01
            for bad in ([0.3] * 6, [float("nan")] + [0.0] * 6):
                time.sleep(1.1)  # the node logs a dropped command at most once a second
                drive([0.3, 0, 0, 0, 0, 0, 0], 0.2)
                drive(bad)
                wait_until(lambda: max(abs(v) for v in joints[-1].velocity) < 0.01, 5.0, "the arm holding")
    finally:
        rclpy.try_shutdown(context=context)
        arm.stop()
    log = (tmp_path / "arm_node.log").read_text()
    assert "command dropped: 6 values (want 7 finite ones)" in log and "command dropped: 7 values" in log, log


def test_in_lockstep_a_learned_ball_in_cup_policy_over_the_arm_interfaces_gives_the_in_process_episode(tmp_path):
    """arm_node (mode lockstep) + controller_node (lockstep) + the unchanged policy node (sim time) over DDS run a
    learned ball-in-cup policy (the study's contextual weights for a target variant): the flange's and the ball's
    positions at every tick (from the arm's markers, kept for a slow reader), the policy's accelerations, and so the
    cost and success, equal the in-process rollout on the articulated arm to the bit. (The policy, fitted on the
    ideal end-effector, misses by 0.26 m on the arm, as the arm study finds of such policies: what is tested is the
    path, through a real dynamic episode.)"""
    root = Path(__file__).resolve().parents[1]
    variant = target_variants("bic")[30]
    weights = load_contextual(root / "results" / "study" / "contextual_bic.npz").weights_for([variant])[0]
    world = ArticulatedArmWorld(PhysicsConfig(arm="iiwa"))
    try:
        reference = run_episode(world, variant, RbfPdPolicy(weights, world.config.control_period))
    finally:
        world.close()
    ticks = len(reference.trajectory.actions)
    domain = new_domain_id()
    arm = node_process([*command("arm_node", "tbtl_sim.ros.arm_node"), "--ros-args", "-p", "mode:=lockstep", "-p",
                        "family:=bic", "-p", "marker_every:=1"], domain, tmp_path, "arm_node")
    controller = node_process([*command("controller_node", "tbtl_control.ros.controller_node"), "--ros-args", "-p",
                               "lockstep:=true"], domain, tmp_path, "controller_node")
    policy = node_process([*command("policy_node", "tbtl_policy.ros.policy_node"), "--ros-args", "-p",
                           "use_sim_time:=true"], domain, tmp_path, "policy_node")
    context = init_context(domain)
    commander = EpisodeCommander(context=context)
    try:
        with spinning_node("recorder", context) as node:
            scene: dict[int, tuple] = {}  # stamp (ns) -> (flange x, z, ball x, z), the newest for each stamp
            accels: dict[int, tuple] = {}

            def on_markers(msg: MarkerArray) -> None:
                by_id = {m.id: m for m in msg.markers}
                stamp = by_id[0].header.stamp.sec * 1_000_000_000 + by_id[0].header.stamp.nanosec
                flange, ball = by_id[0].pose.position, by_id[2].pose.position
                scene[stamp] = (flange.x, flange.z, ball.x, ball.z)

            def on_accel(msg: AccelStamped) -> None:
                accels[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = (msg.accel.linear.x,
                                                                                            msg.accel.linear.z)

            node.create_subscription(MarkerArray, "/tbtl/markers", on_markers,
                                     QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            node.create_subscription(AccelStamped, "/tbtl/ee_accel_cmd", on_accel,
                                     QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            start = node.create_client(Trigger, "/tbtl/start_episode")
            assert start.wait_for_service(timeout_sec=30.0)
            commander.set_policy(weights)
            # the arm publishes tick 0's markers at the reset once it has seen this subscriber
            wait_until(lambda: commander.reset_task(variant) or time.sleep(0.2) or 0 in scene, 30.0, "the scene")
            wait_until(lambda: call_service(start, Trigger.Request(), 10.0).success, 30.0, "the episode's start")
            stamps = [round(k * (1.0 / 120.0) * 1e9) for k in range(ticks + 1)]
            try:
                wait_until(lambda: all(t in scene for t in stamps) and all(t in accels for t in stamps[:-1]), 60.0,
                           "every tick of the episode")
            except AssertionError:
                missing_scene = [t for t in stamps if t not in scene]
                missing_accels = [t for t in stamps[:-1] if t not in accels]
                raise AssertionError(f"the episode did not end within 60 s: scene {len(missing_scene)} of {len(stamps)} "
                                     f"ticks missing (first {missing_scene[:3]}, newest {max(scene, default=None)}); "
                                     f"accelerations {len(missing_accels)} missing (first {missing_accels[:3]}, newest "
                                     f"{max(accels, default=None)})") from None
    finally:
        commander.close()
        rclpy.try_shutdown(context=context)
        policy.stop()
        controller.stop()
        arm.stop()
    trajectory = reference.trajectory
    ee = np.array([scene[t][:2] for t in stamps])
    ball = np.array([scene[t][2:] for t in stamps])
    actions = np.array([accels[t] for t in stamps[:-1]])
    assert np.array_equal(ee, trajectory.ee_position), np.abs(ee - trajectory.ee_position).max()
    assert np.array_equal(ball, trajectory.ball_position), np.abs(ball - trajectory.ball_position).max()
    assert np.array_equal(actions, trajectory.actions), np.abs(actions - trajectory.actions).max()
    over_dds = variant.spec.cost(variant.named(), ee, ball, actions, 1.0 / 120.0)
    assert over_dds.cost == reference.result.cost and over_dds.success == reference.result.success
    assert np.ptp(ee[:, 0]) > 0.3 and over_dds.task_cost < -100.0  # it swung the ball near the cup
