"""Process-wide state a library must leave alone: the environment, the matplotlib backend, the GIL switch
interval, threads. Each test names the defect it catches."""

import os
import subprocess
import sys
import threading

import pytest

from tbtl_learner.core.evaluation import WORKER_THREAD_LIMITS, ProcessPoolEvaluator


def test_the_pool_limits_its_workers_threads_without_touching_this_process(monkeypatch):
    """The pool evaluator used to setdefault OMP/OPENBLAS/MKL_NUM_THREADS in the parent's os.environ."""
    for name in WORKER_THREAD_LIMITS:
        monkeypatch.delenv(name, raising=False)
    before = dict(os.environ)
    pool = ProcessPoolEvaluator(1)
    try:
        assert dict(os.environ) == before
        assert pool.pool.apply(os.getenv, ("OMP_NUM_THREADS",)) == "1"  # the worker has the limit
    finally:
        pool.close()


def test_importing_the_picture_modules_keeps_the_callers_matplotlib_backend():
    """Three modules called matplotlib.use("Agg") at import, switching the backend of whoever imported them."""
    code = ("import matplotlib; matplotlib.use('svg'); import tbtl_sim.figures, tbtl_learner.study.report, "
            "tbtl_learner.demo; print(matplotlib.get_backend())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "svg"


@pytest.fixture
def rclpy_context(monkeypatch):
    import rclpy
    from ros_support import new_domain_id

    from tbtl_learner.ros.commander import init_context

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = init_context(domain_id=new_domain_id())
    yield context
    rclpy.try_shutdown(context=context)


@pytest.mark.ros
def test_a_policy_node_that_refuses_its_parameters_changes_nothing_and_a_stopped_one_restores(rclpy_context,
                                                                                              tmp_path):
    """The policy node set sys.setswitchinterval and started its rate thread before weights_file could fail,
    and never restored the switch interval."""
    from rclpy.parameter import Parameter

    from tbtl_policy.ros.policy_node import PolicyNode

    interval = sys.getswitchinterval()
    threads = set(threading.enumerate())
    with pytest.raises(ValueError, match="does not exist"):
        PolicyNode(context=rclpy_context, parameter_overrides=[
            Parameter("weights_file", value=str(tmp_path / "missing.npz")), Parameter("use_sim_time", value=False)])
    assert sys.getswitchinterval() == interval
    assert not [t for t in set(threading.enumerate()) - threads if t.name == "policy_rate"]
    node = PolicyNode(context=rclpy_context, parameter_overrides=[Parameter("use_sim_time", value=False)])
    assert sys.getswitchinterval() == pytest.approx(1e-4)  # while it runs on the wall clock
    node.destroy_node()
    assert sys.getswitchinterval() == interval
