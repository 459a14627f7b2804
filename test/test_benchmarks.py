"""The benchmark's baseline on another checkout: scripts/baseline_rollouts.py run through bench_inprocess's
run_on_tree, here on this very tree (whose run_episode takes the float loop: the same bits as the baseline's path)."""

import sys
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import InProcessEvaluator, RolloutJob
from tbtl_sim.core.tasks import target_variants

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import bench_inprocess  # noqa: E402


def test_the_baseline_driver_runs_the_saved_jobs_on_a_tree_and_returns_their_results(tmp_path):
    variants = target_variants("throw")[:3]
    rng = np.random.default_rng(0)
    weights = [np.vstack([rng.normal(0.0, 0.05, (26, 2)), [[400.0, 400.0], [40.0, 40.0]]]) for _ in variants]
    jobs_path, out_path = tmp_path / "jobs.npz", tmp_path / "out.npz"
    bench_inprocess.save_jobs(jobs_path, "throw", list(zip(variants, weights)))
    seconds = bench_inprocess.run_on_tree(ROOT, jobs_path, out_path)
    assert 0.0 < seconds < 60.0
    evaluator = InProcessEvaluator()
    try:
        expected = evaluator.evaluate([RolloutJob(v, w) for v, w in zip(variants, weights)])
    finally:
        evaluator.close()
    out = np.load(out_path)
    assert out["cost"].tolist() == [r.cost for r in expected]
    assert out["success"].tolist() == [r.success for r in expected]
