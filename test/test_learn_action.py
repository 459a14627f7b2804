"""The learner node's Learn action over ROS: a tiny budget end to end with feedback and artifacts."""

import threading

import rclpy
from action_msgs.msg import GoalStatus
from ros_support import NodeProcess, command, new_domain_id, start_policy, start_sim, wait_until

from tbtl_learner.commander import GoalSender, call_service, init_context
from tbtl_learner.latent_skills import load_latent_skills, load_policies
from tbtl_msgs.action import Learn
from tbtl_msgs.msg import LearningProgress
from tbtl_msgs.srv import DescribeLatentSkills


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
    learner = NodeProcess([*command("learner_node", "tbtl_learner.learner_node"), "--ros-args",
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
        assert feedback and feedback[-1].progress.run_id == "reach__scratch__0"
        wait_until(lambda: progress, 5.0, "a progress message")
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
        # A bad goal is rejected and the node keeps serving.
        response, _ = send(client, Learn.Goal(family="juggle", method="tensor"))
        assert response is None
        assert learner.running() and sim.running() and policy.running()
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for process in (learner, policy, sim):
            process.stop()
