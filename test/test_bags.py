"""Bags written offline: a recorded rollout reads back; clear errors for bad folders and a full disk."""

import shutil
import subprocess

import numpy as np
import pytest

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.ros.bags import BagError, BagWriter, bag_info, read_messages, write_episode_bag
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
