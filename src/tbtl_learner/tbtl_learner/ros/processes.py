"""Programs (nodes, tools) started as processes and stopped by PID: the one launcher of the main job, the
ROS validation, the tests and the benchmarks.

No rclpy here: the processes are the ROS programs; this only starts and stops them.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path


def command(name: str, module: str) -> list[str]:
    """The console script when it is on PATH (the colcon install), else ``python -m module``."""
    found = shutil.which(name)
    return [found] if found else [sys.executable, "-m", module]


def wait_or_kill(proc: subprocess.Popen, timeout: float = 10.0, group: bool = False) -> int:
    """Wait up to ``timeout`` s for a signalled process to end, then SIGKILL it; its return code. ``group``: the
    process leads a process group of its own, and what is left of that group (the programs a script started) is
    SIGKILLed too, once it has ended or been killed, so nothing it started outlives it."""
    try:
        code = proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        code = proc.wait(5)
    if group:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
    return code


class NodeProcess:
    """One program, its output in ``log`` (None: discarded), in ``env`` (None: this process's environment).

    ``own_group``: the program leads a process group of its own (tests and scripts that start scripts): a
    terminal's Ctrl-C then reaches it only through whoever stops it, and :meth:`stop` leaves nothing of the group
    running (:func:`wait_or_kill`)."""

    def __init__(self, argv: list[str], log: Path | None = None, env: dict[str, str] | None = None,
                 own_group: bool = False) -> None:
        self.log_path = log
        self.own_group = own_group
        if log is not None:
            log.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log, "w") if log is not None else None  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(argv, env=env, stdout=self._log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                                     process_group=0 if own_group else None)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def running(self) -> bool:
        return self.proc.poll() is None

    def send(self, sig: int) -> None:
        """``sig`` to the program, or (``own_group``) to its whole process group, as a terminal's Ctrl-C reaches a
        foreground job: a script started with SIGINT ignored (by a non-interactive shell's ``&``, or ``nohup``)
        cannot trap it, and its programs, which install their own handlers, must get it themselves."""
        if self.running():
            if self.own_group:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(self.proc.pid, sig)
            else:
                self.proc.send_signal(sig)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig``, wait up to ``timeout`` s, then SIGKILL; the return code."""
        self.send(sig)
        code = wait_or_kill(self.proc, timeout, self.own_group)
        if self._log is not None and not self._log.closed:
            self._log.close()
        return code

    def log(self) -> str:
        """What the program wrote so far."""
        if self.log_path is None:
            return ""
        if self._log is not None and not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()


class NodeProcesses:
    """Named programs started together; :meth:`stop` sends SIGINT to all, then SIGKILL after ``timeout``."""

    def __init__(self) -> None:
        self.procs: list[tuple[str, NodeProcess]] = []

    def start(self, name: str, module: str, log: Path, *ros_args: str, env: dict[str, str] | None = None) -> NodeProcess:
        """Run ``name`` (or ``python -m module``) with ``--ros-args ros_args``, output to ``log``."""
        process = NodeProcess([*command(name, module), "--ros-args", *ros_args], log, env)
        self.procs.append((name, process))
        return process

    def check(self) -> None:
        """``RuntimeError`` naming the first program that has exited."""
        for name, process in self.procs:
            if not process.running():
                raise RuntimeError(f"{name} exited with code {process.proc.returncode}; see its log")

    def stop(self, timeout: float = 10.0) -> None:
        for _, process in self.procs:
            process.send(signal.SIGINT)
        for _, process in self.procs:
            process.stop(signal.SIGINT, timeout)

    @property
    def names(self) -> list[str]:
        return [name for name, _ in self.procs]
