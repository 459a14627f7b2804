"""Ctrl-C as a terminal sends it: SIGINT to the sim and policy nodes in the middle of an episode, 20 times.

sim_node segfaulted on about 1 in 10 such stops (its pybullet world closed under a running step) and
printed tracebacks ("failed to create timer: the given context is not valid", "feedback publisher is
invalid", "Failed to send result response"); the policy node logged "publisher's context is invalid".
Every stop must now exit 0 with none of that in the logs, and the interrupted episode's goal must end
with its reason.
"""

import os
import signal
import threading
import time

import numpy as np
import pytest
import rclpy
from ros_support import new_domain_id, start_policy, start_sim, wait_until

from tbtl_learner.ros.commander import EpisodeCommander, EpisodeError, init_context
from tbtl_sim.core.tasks import TaskVariant

pytestmark = pytest.mark.ros
STOPS = int(os.environ.get("TBTL_SHUTDOWN_STOPS", "20"))
SIGNS_OF_TROUBLE = ("Traceback", "Segmentation", "[ERROR]", "context is invalid", "context is not valid",
                    "Failed to", "failed to", "invalid")


def episode_in_background(commander: EpisodeCommander) -> tuple[threading.Thread, list, list]:
    """A 60 s episode run from a thread: (thread, its outcome when it ends, the ticks reported so far)."""
    outcome, ticks = [], []

    def run() -> None:
        try:
            outcome.append(commander.run_episode(duration=60.0, timeout=60.0, feedback=lambda f: ticks.append(f.tick)))
        except EpisodeError as error:
            outcome.append(error)

    runner = threading.Thread(target=run, daemon=True)
    runner.start()
    return runner, outcome, ticks


def test_sigint_mid_episode_stops_both_nodes_cleanly_every_time(tmp_path):
    domain = new_domain_id()
    context = init_context(domain)
    weights = np.zeros((28, 2))
    weights[26], weights[27] = 400.0, 40.0
    try:
        for k in range(STOPS):
            sim = start_sim(domain, tmp_path, "family:=bic", name=f"sim_{k}")
            policy = start_policy(domain, tmp_path, name=f"policy_{k}")
            commander = EpisodeCommander(context=context, node_name=f"shutdown_commander_{k}")
            try:
                commander.wait_for_servers(30.0)
                commander.reset_task(TaskVariant("bic", (0.3, 0.1)))
                commander.set_policy(weights)
                runner, outcome, ticks = episode_in_background(commander)
                wait_until(lambda t=ticks: t, 30.0, "the episode under way")
                time.sleep(0.05 * (k % 4))  # at different points of a tick
                signalled = time.monotonic()
                for process in (sim, policy):
                    process.send(signal.SIGINT)
                codes = [process.proc.wait(20) for process in (sim, policy)]
                exited = time.monotonic() - signalled
                runner.join(10.0)
            finally:
                commander.close()
                for process in (sim, policy):
                    process.stop()
            logs = {name: process.log() for name, process in (("sim_node", sim), ("policy_node", policy))}
            assert codes == [0, 0] and exited < 5.0, (k, codes, exited, logs)
            for name, log in logs.items():
                trouble = [line for line in log.splitlines() if any(sign in line for sign in SIGNS_OF_TROUBLE)]
                assert not trouble, (k, name, trouble)
            assert outcome and not isinstance(outcome[0], EpisodeError), (k, outcome)  # the goal got its result
            assert outcome[0].fault == "sim node stopping" and outcome[0].ticks > 0, outcome[0]
    finally:
        rclpy.try_shutdown(context=context)
