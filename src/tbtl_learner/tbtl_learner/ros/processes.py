"""Nodes (and tools) started as processes by the main job, the ROS validation and the tests; stopped by PID.

No rclpy here: the processes are the ROS programs, this only starts and stops them.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from pathlib import Path


def command(name: str, module: str) -> list[str]:
    """The console script when it is on PATH (the colcon install), else ``python -m module``."""
    found = shutil.which(name)
    return [found] if found else [sys.executable, "-m", module]


def wait_or_kill(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    """Wait up to ``timeout`` s for a signalled process to end, then SIGKILL it; its return code."""
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait(5)


class NodeProcesses:
    """Started programs with a log file each; :meth:`stop` sends SIGINT, then SIGKILL after ``timeout``."""

    def __init__(self) -> None:
        self.procs: list[tuple[str, subprocess.Popen, object]] = []

    def start(self, name: str, module: str, log: Path, *ros_args: str) -> subprocess.Popen:
        """Run ``name`` (or ``python -m module``) with ``--ros-args ros_args``, output to ``log``."""
        log.parent.mkdir(parents=True, exist_ok=True)
        out = open(log, "w")  # noqa: SIM115 - closed in stop()
        proc = subprocess.Popen([*command(name, module), "--ros-args", *ros_args], stdout=out, stderr=subprocess.STDOUT)
        self.procs.append((name, proc, out))
        return proc

    def check(self) -> None:
        """``RuntimeError`` naming the first program that has exited."""
        for name, proc, _ in self.procs:
            if proc.poll() is not None:
                raise RuntimeError(f"{name} exited with code {proc.returncode}; see its log")

    def stop(self, timeout: float = 10.0) -> None:
        for _, proc, _ in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for _, proc, out in self.procs:
            wait_or_kill(proc, timeout)
            out.close()

    @property
    def names(self) -> list[str]:
        return [name for name, _, _ in self.procs]
