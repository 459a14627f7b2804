"""ROS worker namespaces: one CMA-ES population spread over two sim+policy pairs (/w0, /w1)."""

import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rclpy
from ros_support import new_domain_id, node_process

from tbtl_learner.core.evaluation import InProcessEvaluator
from tbtl_learner.core.methods import new_run
from tbtl_learner.ros.commander import init_context
from tbtl_learner.ros.ros_evaluator import RosEvaluator
from tbtl_sim.core.tasks import target_variants

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]


def process_states(pid: int) -> str:
    """The state, signal masks and kernel wait channel of a process and of its children (for a stall's report)."""
    lines = []
    for p in [pid, *[int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]]:
        try:
            status = {k: v.strip() for k, _, v in (line.partition(":") for line in
                                                    Path(f"/proc/{p}/status").read_text().splitlines())}
            wchan = Path(f"/proc/{p}/wchan").read_text()
            cmd = Path(f"/proc/{p}/cmdline").read_text().replace("\0", " ")[:100]
            lines.append(f"{p} {status.get('State')} wchan={wchan} SigBlk={status.get('SigBlk')} "
                         f"SigIgn={status.get('SigIgn')} SigCgt={status.get('SigCgt')} SigPnd={status.get('SigPnd')} "
                         f"ShdPnd={status.get('ShdPnd')}: {cmd}")
        except OSError as error:
            lines.append(f"{p}: {error}")
    return "\nthe script after 40 s:\n" + "\n".join(lines)


def test_two_worker_pairs_share_a_population_and_give_the_in_process_results(tmp_path):
    domain = new_domain_id()
    workers = node_process(["bash", str(ROOT / "scripts" / "ros_workers.sh"), "2"], domain, tmp_path, "ros_workers")
    context = init_context(domain)
    evaluator = None
    try:
        evaluator = RosEvaluator(["/w0", "/w1"], context=context, server_timeout=60.0)
        variants = target_variants("bic", 2)
        over_ros, in_process = (new_run("scratch", variants, budget=40, seed=3) for _ in range(2))
        local = InProcessEvaluator(engine="sequential")  # the engine the sim nodes run
        progress_ros, progress_local = over_ros.step(evaluator), in_process.step(local)  # one generation, 32 rollouts
        local.close()
        assert progress_ros.rollouts_used == progress_local.rollouts_used == 32
        assert progress_ros.mean_cost == progress_local.mean_cost  # bit for bit, whichever pair ran a job
        assert np.array_equal(over_ros.incumbents.cost, in_process.incumbents.cost)
        assert min(evaluator.episodes_per_pair.values()) >= 8, evaluator.episodes_per_pair  # both pairs worked
        assert sum(evaluator.episodes_per_pair.values()) == 32
    finally:
        if evaluator is not None:
            evaluator.close()
        rclpy.try_shutdown(context=context)
        # children.sh gives the nodes one deadline of 30 s in all (a node's own teardown bound is 15 s:
        # lifecycle.TEARDOWN_LIMIT), and its log says how long the stop took; 40 s leaves it that margin. A script
        # that outlives it has its state, signal masks and its children's reported before it is killed (a script
        # started with SIGINT ignored cannot trap it: the masks show it).
        workers.send(signal.SIGINT)
        try:
            workers.proc.wait(timeout=40.0)
            stalled = ""
        except subprocess.TimeoutExpired:
            stalled = process_states(workers.pid)
        code = workers.stop(timeout=5.0)
    log = workers.log_path.read_text()
    assert code == 0, log + stalled
    assert "/w0: sim_node" in log and "/w1: sim_node" in log
