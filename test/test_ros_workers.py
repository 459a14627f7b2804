"""ROS worker namespaces: one CMA-ES population spread over two sim+policy pairs (/w0, /w1)."""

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
        # lifecycle.TEARDOWN_LIMIT), and its log says how long the stop took; 40 s leaves it that margin.
        code = workers.stop(timeout=40.0)
    log = workers.log_path.read_text()
    assert code == 0, log
    assert "/w0: sim_node" in log and "/w1: sim_node" in log
