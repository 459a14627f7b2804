"""The bring-up script starts all three nodes with one parameter file, an episode completes over
ROS, and it stops them cleanly; the launch files, where launch_ros exists."""

import importlib.util
import os
import subprocess
from pathlib import Path

import pytest
from ros_support import new_domain_id, ros_env

ROOT = Path(__file__).resolve().parents[1]


def test_bringup_runs_an_episode_over_ros_and_stops_cleanly(tmp_path):
    params = (ROOT / "src" / "tbtl_bringup" / "config" / "tbtl.yaml").read_text()
    params = params.replace("family: bic", "family: reach").replace("episodes_on_start: 3", "episodes_on_start: 1")
    (tmp_path / "params.yaml").write_text(params)
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "bringup.sh"), str(tmp_path / "params.yaml"),
                           "--duration", "12"], env=ros_env(new_domain_id()), capture_output=True, text=True,
                          timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "episode 1/1 reach" in out and "success" in out, out
    assert "[bringup] stopping" in out
    leftover = subprocess.run(["pgrep", "-f", f"--params-file {tmp_path}"], capture_output=True, text=True)
    assert leftover.stdout.strip() == "", f"processes left running: {leftover.stdout}"


@pytest.mark.skipif(importlib.util.find_spec("launch_ros") is None,
                    reason="launch_ros is not installed (not published on PyPI); the launch files are for apt installs")
def test_launch_files_describe_the_nodes():
    from launch import LaunchDescription

    for path in (ROOT / "src").glob("*/launch/*.launch.py"):
        spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        assert isinstance(module.generate_launch_description(), LaunchDescription)


def test_launch_files_are_valid_python():
    for path in (ROOT / "src").glob("*/launch/*.launch.py"):
        compile(path.read_text(), str(path), "exec")
    assert len(list((ROOT / "src").glob("*/launch/*.launch.py"))) == 4
    assert os.access(ROOT / "scripts" / "bringup.sh", os.R_OK)
