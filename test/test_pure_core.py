"""The numpy core (policy, sim, tasks, learners, tensors) imports no rclpy and no ray (STYLE: pure core,
thin nodes; ray only for the Ray evaluator)."""

import subprocess
import sys

CORE = ["tbtl_policy.network", "tbtl_sim.physics", "tbtl_sim.tasks", "tbtl_sim.episode", "tbtl_sim.figures",
        "tbtl_learner.rollout", "tbtl_learner.demonstrations", "tbtl_learner.evaluation", "tbtl_learner.learning",
        "tbtl_learner.latent_skills", "tbtl_learner.runs", "tbtl_learner.experiments", "tbtl_learner.policy_classes",
        "tbtl_learner.cloning", "tbtl_learner.report"]


def test_core_modules_import_no_rclpy_and_no_ray():
    code = "import sys\n" + "".join(f"import {m}\n" for m in CORE) + "print('rclpy' in sys.modules, 'ray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False False"
