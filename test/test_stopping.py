"""Stopping what runs rollouts in other processes: no pool worker outlives its parent, however the parent ends,
and SIGTERM stops a study as Ctrl-C does (its workers stopped, its finished runs kept)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_support import children, gone, wait_until

pytestmark = pytest.mark.e2e  # each test runs a program of its own and stops it

KILLED_PARENT = """
from tbtl_learner.core.evaluation import ProcessPoolEvaluator
from tbtl_learner.study.schema import timed_learn
from tbtl_sim.core.tasks import target_variants

if __name__ == "__main__":
    pool = ProcessPoolEvaluator(2)
    calls = [(target_variants("reach", 2), "scratch", 10 ** 7, seed, None, "rbf_pd", {}) for seed in (0, 1)]
    print("running", flush=True)
    for _ in pool.map_runs(timed_learn, calls):  # runs of hours: the parent is killed long before
        pass
"""


def test_a_pools_workers_end_with_their_parent_even_when_it_is_killed(tmp_path):
    """A study killed in the middle of its whole runs (SIGKILL: no handler of its own can run) used to leave its
    pool's workers running on to the end of those runs, minutes at full CPU (found 12-21 when a timing study was
    stopped). Each worker now ends within a second of its parent (ProcessPoolEvaluator, PARENT_CHECK_PERIOD)."""
    script = tmp_path / "parent.py"
    script.write_text(KILLED_PARENT)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    kids: list[int] = []
    try:
        assert parent.stdout.readline().strip() == "running"
        time.sleep(3.0)  # the workers are in their runs
        kids = children(parent.pid)
        assert len(kids) >= 2 and not any(gone(pid) for pid in kids)  # 2 workers (and the resource tracker)
        parent.kill()
        parent.wait(timeout=10)
        wait_until(lambda: all(gone(pid) for pid in kids), 10.0, "every child to end with its killed parent")
    finally:
        parent.kill()
        for pid in kids:
            if not gone(pid):
                os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("stop", ["sigterm", "ctrl_c"])
def test_a_study_stopped_by_sigterm_or_ctrl_c_stops_its_workers_keeps_its_journal_and_says_so(tmp_path, stop):
    """``kill``, ``timeout`` and job schedulers send SIGTERM to the study; it used to end at once without closing
    its pool (the workers ran on as orphans, the resource tracker warned of leaked semaphores). Ctrl-C sends SIGINT
    to the study and its workers, and each worker printed a KeyboardInterrupt's traceback. Now both are a
    KeyboardInterrupt of the study alone: the pool is stopped before it exits with 128 + the signal, says how to
    resume, and prints no traceback."""
    out = tmp_path / "out"
    command = [sys.executable, "-m", "tbtl_learner.study", "transfer", "--quick", "--budget", "40000",
               "--families", "reach", "--methods", "scratch", "direct", "--workers", "2",
               "--out", str(out), "--cache", str(tmp_path / "cache")]
    # its own process group, as a terminal's foreground job, with SIGINT's default action (a background job of a
    # shell ignores SIGINT, and so would the study)
    study = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    kids: list[int] = []
    try:
        deadline = time.monotonic() + 120.0
        while not (out / "transfer.runs.jsonl").exists():  # the journal opens when the runs start
            assert study.poll() is None and time.monotonic() < deadline, "the study ended before its runs began"
            time.sleep(0.2)
        time.sleep(2.0)
        kids = children(study.pid)
        workers = [pid for pid in kids if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()]
        assert len(workers) == 2  # (the other child is multiprocessing's resource tracker)
        if stop == "sigterm":
            sent = signal.SIGTERM
            study.send_signal(sent)
        else:
            sent = signal.SIGINT
            os.killpg(study.pid, sent)
        _, stderr = study.communicate(timeout=30)
        assert study.returncode == 128 + sent, stderr
        assert f"stopped by {sent.name}" in stderr and "the same command resumes" in stderr
        assert "Traceback" not in stderr and "leaked semaphore" not in stderr, stderr
        assert all(gone(pid) for pid in workers)  # stopped by the study, not left to end by themselves
        wait_until(lambda: all(gone(pid) for pid in kids), 10.0, "the resource tracker, too, to see the study end")
        journal = (out / "transfer.runs.jsonl").read_text().splitlines()
        assert "study_key" in json.loads(journal[0])  # the journal the same command resumes from
    finally:
        study.kill()
        for pid in kids:
            if not gone(pid):
                os.kill(pid, signal.SIGKILL)
