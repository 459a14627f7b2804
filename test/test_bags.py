"""Bags: a recorded rollout reads back with its QoS and distribution; clear errors for bad folders and a full
disk; ``tbtl record`` adds late topics and ``tbtl bag play`` republishes with the recorded QoS."""

import select
import shutil
import signal
import subprocess
import threading
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_support import command, new_domain_id, ros_env, wait_until
from rosbags.interfaces import QosReliability

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.ros.bags import BagError, BagWriter, bag_info, playback_qos, read_messages, write_episode_bag
from tbtl_learner.ros.commander import init_context
from tbtl_msgs.msg import ArmState
from tbtl_sim.core.tasks import source_variants


def episode():
    variant = source_variants("bic", 1)[0]
    w = np.zeros((28, 2))
    w[26], w[27] = 400.0, 40.0
    rollout = InProcessRollout()
    return variant, rollout(variant, w), rollout.control_period


def test_an_episode_bag_reads_back(tmp_path):
    variant, ep, dt = episode()
    counts = write_episode_bag(ep, variant, tmp_path / "bag", dt)
    info = bag_info(tmp_path / "bag")
    assert info["storage"] == "mcap" and counts["/tbtl/arm_state"] == 601
    assert info["topics"]["/tbtl/ee_accel_cmd"]["count"] == 600
    states = read_messages(tmp_path / "bag", "/tbtl/arm_state")
    assert [s.tick for s in states] == list(range(601))
    assert np.allclose([s.position for s in states], ep.trajectory.ee_position)


def test_a_bag_records_the_offered_qos_and_the_distribution(tmp_path):
    """As rosbag2: metadata.yaml names the distribution and each topic's offered QoS (arm_state is
    published best effort by sim_node, commands reliable by policy_node)."""
    variant, ep, dt = episode()
    write_episode_bag(ep, variant, tmp_path / "bag", dt)
    metadata = (tmp_path / "bag" / "metadata.yaml").read_text()
    assert "ros_distro: jazzy" in metadata and "offered_qos_profiles: []" not in metadata
    info = bag_info(tmp_path / "bag")
    assert info["ros_distro"] == "jazzy"
    state, command = info["topics"]["/tbtl/arm_state"]["offered_qos"], info["topics"]["/tbtl/ee_accel_cmd"]["offered_qos"]
    assert [q.reliability for q in state] == [QosReliability.BEST_EFFORT] and state[0].depth == 5
    assert [q.reliability for q in command] == [QosReliability.RELIABLE] and command[0].depth == 10
    assert playback_qos(state).reliability == ReliabilityPolicy.BEST_EFFORT
    assert playback_qos(command).reliability == ReliabilityPolicy.RELIABLE
    assert playback_qos(state + command).reliability == ReliabilityPolicy.BEST_EFFORT  # as ros2 bag play


@pytest.mark.ros
def test_record_adds_late_topics_and_play_republishes_with_the_recorded_qos(tmp_path):
    """``tbtl record`` started before any publisher adds the topics as they appear (it used to take the
    list once); ``tbtl bag play`` republishes each topic with the QoS its publishers offered."""
    domain = new_domain_id()
    context = init_context(domain)
    node = rclpy.create_node("bag_peer", context=context)
    bag = tmp_path / "late"
    recorder = subprocess.Popen([*command("tbtl", "tbtl_learner.tools.cli"), "record", "-o", str(bag), "--wait", "0.5"],
                                env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # The recorder is up and took its first topic list (nothing yet) before the publishers exist: a fixed
        # 2 s sleep was too short on a loaded machine, and the recorder then found both topics at its start.
        assert select.select([recorder.stdout], [], [], 60.0)[0], "the recorder printed nothing in 60 s"
        first = recorder.stdout.readline()
        assert "recording nothing yet" in first, first
        late = node.create_publisher(ArmState, "/tbtl/late_states", qos_profile_sensor_data)
        reliable = node.create_publisher(ArmState, "/tbtl/late_reliable", QoSProfile(depth=50))
        wait_until(lambda: late.get_subscription_count() and reliable.get_subscription_count(), 30.0,
                   "the recorder to add the late topics")
        time.sleep(0.5)
        for k in range(40):
            late.publish(ArmState(tick=k))
            reliable.publish(ArmState(tick=k))
            time.sleep(0.005)
        time.sleep(0.5)
        recorder.send_signal(signal.SIGINT)
        rest, _ = recorder.communicate(timeout=20)
        output = first + rest
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 0, output
    assert "added /tbtl/late_states at +" in output and "added /tbtl/late_reliable at +" in output, output
    info = bag_info(bag)
    assert info["topics"]["/tbtl/late_reliable"]["count"] == 40
    assert [q.reliability for q in info["topics"]["/tbtl/late_states"]["offered_qos"]] == [QosReliability.BEST_EFFORT]
    assert [q.reliability for q in info["topics"]["/tbtl/late_reliable"]["offered_qos"]] == [QosReliability.RELIABLE]

    received = []
    node.create_subscription(ArmState, "/tbtl/late_reliable", lambda m: received.append(m.tick), QoSProfile(depth=100))
    node.create_subscription(ArmState, "/tbtl/late_states", lambda m: None, qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    player = subprocess.Popen([*command("tbtl", "tbtl_learner.tools.cli"), "bag", "play", str(bag), "--rate", "4",
                               "--delay", "0.5", "--wait-for-subscribers", "20"], env=ros_env(domain),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_until(lambda: node.get_publishers_info_by_topic("/tbtl/late_states"), 20.0, "the player's publishers")
        offered = {t: node.get_publishers_info_by_topic(t)[0].qos_profile.reliability
                   for t in ("/tbtl/late_states", "/tbtl/late_reliable")}
        output, _ = player.communicate(timeout=60)
        # The player has sent everything when it exits; the spinning thread may still be handing the last
        # reliable messages to the callback (a fresh clone once saw 28 of 40 at this point).
        wait_until(lambda: len(received) >= 40, 10.0, "the 40 reliable messages at the subscriber")
    finally:
        if player.poll() is None:
            player.kill()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert player.returncode == 0, output
    assert offered == {"/tbtl/late_states": ReliabilityPolicy.BEST_EFFORT,
                       "/tbtl/late_reliable": ReliabilityPolicy.RELIABLE}
    assert "played 80 messages" in output and received == list(range(40)), (output, received)


def test_bad_output_folders_are_named(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "exists")
    with pytest.raises(BagError, match="does not exist"):
        BagWriter(tmp_path / "no" / "such" / "bag")
    with pytest.raises(BagError, match="not a rosbag2 folder"):
        bag_info(tmp_path / "exists")


@pytest.fixture
def tiny_disk(tmp_path):
    mount_point = tmp_path / "tiny"
    mount_point.mkdir()
    if shutil.which("mount") is None or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=48k", "tmpfs", str(mount_point)], capture_output=True).returncode:
        pytest.skip("cannot mount a small tmpfs here (needs root) to fill a disk")
    yield mount_point
    # Lazy: the failed writer may still hold its file open until it is garbage-collected.
    subprocess.run(["umount", "-l", str(mount_point)], check=False)


def test_a_full_disk_gives_a_clear_error(tiny_disk):
    variant, ep, dt = episode()
    with pytest.raises(BagError, match="No space left on device"):
        write_episode_bag(ep, variant, tiny_disk / "bag", dt)
