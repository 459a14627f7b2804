"""The learner node's Learn action over ROS: a tiny budget end to end with feedback and artifacts."""

import re
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import rclpy
from action_msgs.msg import GoalStatus
from ros_support import (
    command,
    new_domain_id,
    node_process,
    spinning_node,
    start_learner,
    start_policy,
    start_sim,
    wait_until,
)

from tbtl_learner.core.artifacts import load_latent_skills, load_library, load_policies, save_contextual
from tbtl_learner.core.contextual import fit_contextual
from tbtl_learner.core.evaluation import InProcessEvaluator, RolloutJob
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.core.sources import imitation_sources
from tbtl_learner.ros.commander import EpisodeCommander, GoalSender, call_service, init_context, task_spec
from tbtl_msgs.action import Learn
from tbtl_msgs.msg import LearningProgress, TaskSpec
from tbtl_msgs.srv import AddToLibrary, ContextualPolicy, DescribeLatentSkills
from tbtl_policy.core.network import weights_from_message_fields
from tbtl_sim.core.physics import PhysicsConfig, StringModel
from tbtl_sim.core.tasks import source_variants, target_variants

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("basis_count", "actuator_count", "theta", "psi", "basis_first_centre", "basis_last_centre", "basis_width",
          "control_period")  # of PolicyWeights


def send(client: GoalSender, goal: Learn.Goal, timeout: float = 120.0):
    feedback = []
    handle = client.send(goal, lambda m: feedback.append(m.feedback), 20.0, "learn goal")
    if not handle.accepted:
        return None, feedback
    result_future = handle.get_result_async()
    wait_until(result_future.done, timeout, "the learn result")
    return result_future.result(), feedback


def test_learn_action_over_ros_and_in_process(tmp_path):
    domain = new_domain_id()
    sim, policy = start_sim(domain, tmp_path), start_policy(domain, tmp_path)
    learner = node_process([*command("learner_node", "tbtl_learner.ros.learner_node"), "--ros-args",
                           "-p", f"runs_dir:={tmp_path / 'runs'}"], domain, tmp_path, "learner_node")
    context = init_context(domain)
    node = rclpy.create_node("learn_test", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    progress: list[LearningProgress] = []
    node.create_subscription(LearningProgress, "/tbtl/learner/progress", progress.append, 10)
    client = GoalSender(node, Learn, "/tbtl/learn")
    try:
        assert client.wait_for_server(timeout_sec=30.0)
        # Over ROS: one generation of scratch CMA-ES on one reach task (16 rollouts on the sim node).
        goal = Learn.Goal(family="reach", method="scratch", target_task_count=1, rollout_budget=16, seed=0,
                          evaluator="ros")
        response, feedback = send(client, goal)
        assert response.status == GoalStatus.STATUS_SUCCEEDED, response.result.message
        result = response.result
        assert result.success and result.final_progress.rollouts_used == 16
        # "success: true" is the run's; the message says how many targets it solved (it read "success rate 0%")
        assert re.fullmatch(r"run completed: [01] of 1 targets solved \(success rate (0|100)%\) after 16 rollouts",
                            result.message), result.message
        assert feedback and feedback[-1].progress.run_id == "reach__scratch__0"
        wait_until(lambda: progress, 5.0, "a progress message")
        assert progress[0].header.stamp.sec > 0  # stamped (it was 0)
        weights, meta = load_policies(f"{result.artifact_path}/policies.npz")
        assert weights.shape == (1, 28, 2) and meta["method"] == "scratch"
        # In-process: tensor transfer from imitation throw sources to two BIC targets.
        goal = Learn.Goal(family="bic", method="tensor", source_artifact="imitation:throw", target_task_count=2,
                          rollout_budget=60, seed=1, evaluator="inprocess")
        response, feedback = send(client, goal)
        assert response.status == GoalStatus.STATUS_SUCCEEDED, response.result.message
        assert response.result.final_progress.rollouts_used <= 60 and len(feedback) >= 2
        skills = load_latent_skills(f"{response.result.artifact_path}/latent_skills.npz")
        assert skills.latent.shape == (28, 2, 2) and skills.metadata["families"] == ["bic"]
        describe = node.create_client(DescribeLatentSkills, "/tbtl/describe_latent_skills")
        assert describe.wait_for_service(timeout_sec=10.0)
        description = call_service(describe, DescribeLatentSkills.Request())
        assert description.available and "latent_shape: [28, 2, 2]" in description.description
        # Every node of the learner lives in /tbtl (its commander sat in the root namespace).
        names = node.get_node_names_and_namespaces()
        assert ("learner_commander", "/tbtl") in names and not [n for n in names if n[1] == "/" and "learner" in n[0]]
        # A bad goal is aborted at once with the reason, and the node keeps serving.
        response, _ = send(client, Learn.Goal(family="juggle", method="tensor"))
        assert not response.result.success and "juggle" in response.result.message
        assert learner.running() and sim.running() and policy.running()
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for process in (learner, policy, sim):
            process.stop()


class LearnClient:
    """A node with a Learn goal sender on its own context (for the tests below)."""

    def __init__(self, domain: int, action: str) -> None:
        self.context = init_context(domain)
        self.node = rclpy.create_node("learn_client", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self.spinner.start()
        self.client = GoalSender(self.node, Learn, action)
        assert self.client.wait_for_server(timeout_sec=30.0)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def test_the_module_form_of_the_learner_reports_progress_and_refuses_what_it_cannot_do(tmp_path):
    """``python -m tbtl_learner.ros.learner_node`` (the launcher's fallback) raised NameError at its first
    progress report; a goal re-sent with other sources resumed the old run; a budget below one generation
    'succeeded' with 0 rollouts (now it spends exactly its budget in a cut generation); a count of 0
    silently meant 4 targets."""
    domain = new_domain_id()
    learner = node_process([sys.executable, "-m", "tbtl_learner.ros.learner_node", "--ros-args",
                           "-p", f"runs_dir:={tmp_path / 'runs'}"], domain, tmp_path, "learner_module")
    client = LearnClient(domain, "/tbtl/learn")
    try:
        goal = Learn.Goal(family="reach", method="direct", source_artifact="imitation:reach", target_task_count=1,
                          rollout_budget=16, seed=3, evaluator="inprocess")
        response, feedback = send(client.client, goal)
        assert response.status == GoalStatus.STATUS_SUCCEEDED, (response.result.message, learner.log())
        assert feedback and feedback[-1].progress.rollouts_used == 16
        other = Learn.Goal(family="reach", method="direct", source_artifact="imitation:throw", target_task_count=1,
                           rollout_budget=16, seed=3, evaluator="inprocess")
        response, _ = send(client.client, other)
        assert response.status == GoalStatus.STATUS_ABORTED
        assert "holds a run of another request (it differs in source_artifact, sources)" in response.result.message
        tiny = Learn.Goal(family="reach", method="scratch", target_task_count=4, rollout_budget=20, seed=4,
                          evaluator="inprocess")
        response, feedback = send(client.client, tiny)
        assert response.status == GoalStatus.STATUS_SUCCEEDED and response.result.success
        assert feedback[-1].progress.rollouts_used == 20 and response.result.final_progress.rollouts_used == 20
        response, _ = send(client.client, Learn.Goal(family="reach", method="scratch", rollout_budget=100))
        # target_task_count 0: refused with the reason, not replaced by a default
        assert response.status == GoalStatus.STATUS_ABORTED and "target_task_count" in response.result.message
        assert learner.running(), learner.log()
    finally:
        client.close()
        learner.stop()


def test_the_learner_learns_in_the_world_of_the_shared_parameter_file(tmp_path):
    """A changed control_rate got every set_policy of the learner rejected (it sent 1/120 s policies), and a
    changed string_stiffness made its pool learn in another world than the sim node's."""
    shipped = (ROOT / "src" / "tbtl_bringup" / "config" / "tbtl.yaml").read_text()
    assert "    control_rate: 120.0" in shipped and "    string_stiffness: 100.0" in shipped
    params = tmp_path / "params.yaml"
    params.write_text(shipped.replace("    control_rate: 120.0", "    control_rate: 60.0")
                      .replace("    string_stiffness: 100.0", "    string_stiffness: 200.0")
                      .replace("episodes_on_start: 3", "episodes_on_start: 0")
                      .replace("runs_dir: out/runs", f"runs_dir: {tmp_path / 'runs'}"))
    domain = new_domain_id()
    nodes = [node_process([*command(name, module), "--ros-args", "--params-file", str(params)], domain, tmp_path, name)
             for name, module in (("sim_node", "tbtl_sim.ros.sim_node"), ("policy_node", "tbtl_policy.ros.policy_node"),
                                  ("learner_node", "tbtl_learner.ros.learner_node"))]
    client = LearnClient(domain, "/tbtl/learn")
    try:
        over_ros = Learn.Goal(family="reach", method="scratch", target_task_count=1, rollout_budget=16, seed=0,
                              evaluator="ros")
        response, _ = send(client.client, over_ros)
        assert response.status == GoalStatus.STATUS_SUCCEEDED, response.result.message
        in_process = Learn.Goal(family="bic", method="scratch", target_task_count=1, rollout_budget=16, seed=0,
                                evaluator="inprocess")
        response, _ = send(client.client, in_process)
        assert response.status == GoalStatus.STATUS_SUCCEEDED, response.result.message
        weights, meta = load_policies(f"{response.result.artifact_path}/policies.npz")
        variant = target_variants("bic", 1)[0]
        world = PhysicsConfig(control_rate=60.0, string=StringModel(stiffness=200.0))
        for config, equal in ((world, True), (PhysicsConfig(), False)):
            rollout = InProcessRollout(config)
            cost = rollout(variant, weights[0]).result.cost
            rollout.close()
            assert (cost == meta["costs"][0]) is equal, (config, cost, meta["costs"][0])
    finally:
        client.close()
        for process in reversed(nodes):
            process.stop()


def test_the_contextual_policy_service_gives_a_task_specs_zero_shot_policy_that_runs_on_the_sim(tmp_path):
    """contextual_policy: the learner node answers a TaskSpec with W(c) of the family's contextual weights (here
    fitted to four imitation reach sources); the policy goes to the sim node as it comes and scores there as it
    does in-process. Bad requests are refused with the reason."""
    sources = imitation_sources("reach", 4, cache=tmp_path / "sources")
    evaluator = InProcessEvaluator()
    contextual = fit_contextual("reach", source_variants("reach", 4), np.asarray(sources.source_weights), evaluator)
    save_contextual(contextual, tmp_path / "contextual" / "contextual_reach.npz")
    domain = new_domain_id()
    sim, policy = start_sim(domain, tmp_path), start_policy(domain, tmp_path)
    learner = start_learner(domain, tmp_path, f"contextual_dir:={tmp_path / 'contextual'}")
    context = init_context(domain)
    commander = EpisodeCommander(context=context)
    try:
        with spinning_node("contextual_test", context) as node:
            client = node.create_client(ContextualPolicy, "/tbtl/contextual_policy")
            variant = target_variants("reach", 30)[29]
            response = call_service(client, ContextualPolicy.Request(task=task_spec(variant)), timeout=30.0)
            assert response.success, response.message
            assert response.regression == contextual.regression
            assert response.weights_file == str(tmp_path / "contextual" / "contextual_reach.npz")
            weights = weights_from_message_fields(**{f: getattr(response.weights, f) for f in FIELDS}).weights
            assert np.allclose(weights, contextual.weights_for([variant])[0])
            commander.wait_for_servers(30.0)
            commander.reset_task(variant)
            commander.set_policy(weights)
            over_ros = commander.run_episode()
            in_process = evaluator.evaluate([RolloutJob(variant, weights)])[0]
            assert over_ros.success == in_process.success and abs(over_ros.cost - in_process.cost) < 1e-6
            refused = call_service(client, ContextualPolicy.Request(task=TaskSpec(
                family="reach", parameter_names=["target_x", "target_z"], parameter_values=[0.9, 0.0])), timeout=10.0)
            assert not refused.success and "outside its range" in refused.message
            missing = call_service(client, ContextualPolicy.Request(task=task_spec(target_variants("bic", 1)[0])),
                                   timeout=10.0)
            assert not missing.success and "no artifact at" in missing.message and "contextual_bic.npz" in missing.message
    finally:
        commander.close()
        rclpy.try_shutdown(context=context)
        evaluator.close()
        for process in (learner, policy, sim):
            process.stop()


def test_the_learner_node_grows_a_skill_library_and_learns_a_new_family_from_it(tmp_path):
    """add_to_library after two learn goals of two families (versions 1 and 2 of one library file); then a learn
    goal of a third family transfers from the library (source_artifact "library") with feedback as any goal."""
    domain = new_domain_id()
    library_path = tmp_path / "library.npz"
    learner = start_learner(domain, tmp_path, f"runs_dir:={tmp_path / 'runs'}", f"library_path:={library_path}")
    context = init_context(domain)
    try:
        with spinning_node("library_test", context) as node:
            client = GoalSender(node, Learn, "/tbtl/learn")
            add = node.create_client(AddToLibrary, "/tbtl/add_to_library")
            assert client.wait_for_server(timeout_sec=30.0)
            refused = call_service(add, AddToLibrary.Request(), timeout=20.0)
            assert not refused.success and "complete a learn goal first" in refused.message
            for version, family in enumerate(("reach", "throw"), start=1):
                goal = Learn.Goal(family=family, method="scratch", target_task_count=2, rollout_budget=32, seed=0)
                response, _ = send(client, goal)
                assert response.status == GoalStatus.STATUS_SUCCEEDED, response.result.message
                added = call_service(add, AddToLibrary.Request(), timeout=20.0)
                assert added.success, added.message
                assert (added.version, added.task_count) == (version, 2 * version)
                assert list(added.families) == sorted(["reach", "throw"][:version])
                assert added.library_file == str(library_path) and len(added.ranks) == 3
            library = load_library(library_path)
            assert library.version == 2 and library.families == ["reach"] * 2 + ["throw"] * 2
            assert library.history[1]["start"] == "previous version"
            goal = Learn.Goal(family="bic", method="shaped", source_artifact="library", target_task_count=1,
                              rollout_budget=30, seed=0)
            response, feedback = send(client, goal)
            assert response.status == GoalStatus.STATUS_SUCCEEDED, response.result.message
            assert response.result.final_progress.rollouts_used == 30 and feedback
            missing = Learn.Goal(family="bic", method="tensor", source_artifact=f"library:{tmp_path / 'none.npz'}",
                                 target_task_count=1, rollout_budget=30, seed=1)
            response, _ = send(client, missing)
            assert response.status == GoalStatus.STATUS_ABORTED and "no artifact at" in response.result.message
    finally:
        rclpy.try_shutdown(context=context)
        learner.stop()
