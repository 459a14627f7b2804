"""learner_node: learning runs as the ``learn`` action, latent-skill services, start-up episodes.

* Action ``learn`` (tbtl_msgs/Learn): learns ``target_task_count`` target variants of ``family`` by
  ``method`` (scratch | direct | matrix | tensor | curriculum) within ``rollout_budget`` rollouts,
  on the ``evaluator`` (inprocess | pool | ray | ros: the sim and policy nodes under this node's
  namespace, or the pairs named by ``ros_workers``). Sources for direct/matrix/tensor: ``source_artifact`` = a latent-skill file,
  ``imitation:FAMILY`` (imitation of computed demonstrations), or "" = the tensor loaded with
  ``load_latent_skills`` / learned last. Feedback and ``learner/progress`` (LearningProgress) every
  generation; cancel stops after the current generation and saves a checkpoint; sending the same
  goal again (same family, method, seed) resumes from it. Results go to ``runs_dir/RUN_ID/``:
  ``checkpoint.pkl``, ``policies.npz``, ``latent_skills.npz``.
* Services ``save_latent_skills``, ``load_latent_skills``, ``describe_latent_skills``.
* Start-up episodes: with ``episodes_on_start`` > 0 it imitates computed demonstrations of the
  first source variants of ``family`` and runs them over ROS through the EpisodeCommander; with
  ``record_best`` the best one is written as a rosbag2 bag.

Long work runs outside the executor's callbacks' way: start-up episodes in a thread, learning in
the action's execute callback on a multi-threaded executor (so cancel requests are served).
"""

from __future__ import annotations

import threading
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from tbtl_learner.bags import write_episode_bag
from tbtl_learner.commander import EpisodeCommander, EpisodeError
from tbtl_learner.demonstrations import imitation_policy
from tbtl_learner.evaluation import make_evaluator
from tbtl_learner.experiments import imitation_sources
from tbtl_learner.latent_skills import LatentSkills, load_latent_skills, save_latent_skills
from tbtl_learner.rollout import InProcessRollout
from tbtl_learner.ros_evaluator import RosEvaluator
from tbtl_learner.runs import LearnRequest, run_learning
from tbtl_msgs.action import Learn
from tbtl_msgs.msg import LearningProgress
from tbtl_msgs.srv import DescribeLatentSkills, LoadLatentSkills, SaveLatentSkills
from tbtl_sim.physics import ArmWorld
from tbtl_sim.tasks import FAMILIES, source_variants

PARAMETERS = {
    "family": ("bic", ParameterDescriptor(description="skill family of the start-up episodes: reach | throw | bic | cast",
                                          read_only=True, type=ParameterType.PARAMETER_STRING)),
    "episodes_on_start": (0, ParameterDescriptor(
        description="imitation episodes to run over ROS at start (0 = none)", read_only=True,
        type=ParameterType.PARAMETER_INTEGER)),
    "record_best": ("", ParameterDescriptor(
        description="bag folder for the best start-up episode (\"\" = no bag)", read_only=True,
        type=ParameterType.PARAMETER_STRING)),
    "server_timeout": (30.0, ParameterDescriptor(
        description="s to wait for the sim and policy servers", read_only=True, type=ParameterType.PARAMETER_DOUBLE)),
    "runs_dir": ("out/runs", ParameterDescriptor(
        description="folder of learning runs (checkpoints, policies, latent skills)", read_only=True,
        type=ParameterType.PARAMETER_STRING)),
    "ros_workers": ([""], ParameterDescriptor(
        description="namespaces of the sim+policy pairs the ros evaluator spreads rollouts over "
                    "([\"\"] = the pair in this node's namespace), e.g. [/w0, /w1] (scripts/ros_workers.sh)",
        read_only=True, type=ParameterType.PARAMETER_STRING_ARRAY)),
    "ray_address": ("", ParameterDescriptor(
        description="Ray cluster of the ray evaluator (\"\" = start Ray locally; e.g. ray://head:10001)",
        read_only=True, type=ParameterType.PARAMETER_STRING)),
    "pool_workers": (0, ParameterDescriptor(
        description="worker processes of the pool evaluator, actors of the ray evaluator (0 = one per core)",
        read_only=True,
        type=ParameterType.PARAMETER_INTEGER)),
}


class LearnerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("learner_node", namespace="/tbtl", **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        self.family = self.get_parameter("family").value
        if self.family not in FAMILIES:
            raise ValueError(f"parameter family must be one of {FAMILIES}, got {self.family!r}")
        self.episodes_on_start = int(self.get_parameter("episodes_on_start").value)
        if not 0 <= self.episodes_on_start <= 1000:
            raise ValueError(f"episodes_on_start must be in 0..1000, got {self.episodes_on_start}")
        self.commander = EpisodeCommander(self.get_namespace(), node_name="learner_commander", context=self.context)
        self.skills: LatentSkills | None = None
        self._cancel = threading.Event()
        self._learning = threading.Lock()
        self.progress_pub = self.create_publisher(LearningProgress, "learner/progress", 10)
        group = ReentrantCallbackGroup()
        self._learn_server = ActionServer(self, Learn, "learn", execute_callback=self._execute_learn,
                                          goal_callback=self._on_learn_goal, cancel_callback=self._on_cancel,
                                          callback_group=group)
        self.create_service(SaveLatentSkills, "save_latent_skills", self._on_save, callback_group=group)
        self.create_service(LoadLatentSkills, "load_latent_skills", self._on_load, callback_group=group)
        self.create_service(DescribeLatentSkills, "describe_latent_skills", self._on_describe, callback_group=group)
        self.done = threading.Event()
        self.worker = threading.Thread(target=self._start_up_episodes, daemon=True)
        self.worker.start()
        self.get_logger().info(f"ready: learn action {self.get_namespace()}/learn")

    def _start_up_episodes(self) -> None:
        try:
            if self.episodes_on_start == 0:
                return
            self.commander.wait_for_servers(float(self.get_parameter("server_timeout").value))
            world = ArmWorld()
            best = None
            for i, variant in enumerate(source_variants(self.family, self.episodes_on_start)):
                weights = imitation_policy(variant, world, seed=i)
                result = self.commander.run(variant, weights)
                self.get_logger().info(
                    f"episode {i + 1}/{self.episodes_on_start} {self.family} {variant.named()}: "
                    f"{'success' if result.success else 'miss'}, cost {result.cost:.3f}"
                    + (f", fault: {result.fault}" if result.fault else ""))
                if best is None or result.cost < best[0]:
                    best = (result.cost, variant, weights)
            world.close()
            path = self.get_parameter("record_best").value
            if path and best is not None:
                rollout = InProcessRollout()
                episode = rollout(best[1], best[2])  # deterministic: the same trajectory as over ROS
                counts = write_episode_bag(episode, best[1], path, rollout.control_period)
                self.get_logger().info(f"best episode (cost {best[0]:.3f}) recorded to {path}: {counts}")
        except EpisodeError as error:
            self.get_logger().error(f"start-up episodes failed: {error}")
        finally:
            self.done.set()

    # ------------------------------------------------------------------ latent-skill services
    def _on_save(self, request, response):
        if self.skills is None:
            response.success, response.message = False, "no latent skills yet (learn or load some first)"
            return response
        try:
            save_latent_skills(self.skills, request.path)
        except OSError as error:
            response.success, response.message = False, f"cannot write {request.path}: {error}"
            return response
        response.success, response.message = True, f"saved to {request.path}"
        return response

    def _on_load(self, request, response):
        try:
            self.skills = load_latent_skills(request.path)
        except ValueError as error:
            response.success, response.message = False, str(error)
            return response
        response.success, response.message, response.description = True, "loaded", self.skills.describe()
        return response

    def _on_describe(self, request, response):
        response.available = self.skills is not None
        response.description = self.skills.describe() if self.skills is not None else ""
        return response

    # ------------------------------------------------------------------ the learn action
    def _on_learn_goal(self, goal: Learn.Goal) -> GoalResponse:
        try:
            LearnRequest.from_goal(goal)
        except ValueError as error:
            self.get_logger().warning(f"learn goal rejected: {error}")
            return GoalResponse.REJECT
        if self._learning.locked():
            self.get_logger().warning("learn goal rejected: a learning run is in progress")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, _goal_handle) -> CancelResponse:
        self._cancel.set()
        return CancelResponse.ACCEPT

    def _execute_learn(self, goal_handle) -> Learn.Result:
        result = Learn.Result()
        with self._learning:
            self._cancel.clear()
            request = LearnRequest.from_goal(goal_handle.request)
            evaluator = None
            try:
                sources = self._sources(request)
                evaluator = self._evaluator(request.evaluator)
                runs_dir = Path(self.get_parameter("runs_dir").value)

                def report(progress, stage_family: str) -> None:
                    msg = progress_message(request, progress, stage_family)
                    self.progress_pub.publish(msg)
                    goal_handle.publish_feedback(Learn.Feedback(progress=msg))

                outcome = run_learning(request, sources, evaluator, runs_dir, report, self._cancel.is_set)
                if outcome.skills is not None:
                    self.skills = outcome.skills
                result.final_progress = progress_message(request, outcome.last_progress, request.family)
                result.artifact_path = str(outcome.run_dir)
                result.success = not outcome.stopped
                result.message = (f"canceled after generation {outcome.generations}; send the same goal to resume"
                                  if outcome.stopped else
                                  f"success rate {outcome.result.success_rate:.0%} after {outcome.result.rollouts_used} rollouts")
                self.get_logger().info(f"learn {request.run_id}: {result.message}")
                if outcome.stopped:
                    goal_handle.canceled()
                else:
                    goal_handle.succeed()
            except (ValueError, EpisodeError, OSError) as error:
                result.success, result.message = False, str(error)
                self.get_logger().error(f"learn failed: {error}")
                goal_handle.abort()
            finally:
                if evaluator is not None:
                    evaluator.close()
        return result

    def _sources(self, request: LearnRequest) -> LatentSkills | None:
        if request.method in ("scratch", "curriculum"):
            return None
        if request.source_artifact.startswith("imitation:"):
            return imitation_sources(request.source_artifact.split(":", 1)[1])
        if request.source_artifact:
            return load_latent_skills(request.source_artifact)
        if self.skills is None:
            raise ValueError(f"method {request.method} needs sources: give source_artifact (a latent-skill file "
                             "or imitation:FAMILY) or load latent skills first")
        return self.skills

    def _evaluator(self, kind: str):
        if kind == "ros":
            workers = [name for name in self.get_parameter("ros_workers").value if name]
            return RosEvaluator(workers or self.get_namespace(), context=self.context,
                                server_timeout=float(self.get_parameter("server_timeout").value))
        workers = int(self.get_parameter("pool_workers").value) or None
        if kind == "ray":
            return make_evaluator("ray", workers, address=self.get_parameter("ray_address").value or None)
        return make_evaluator(kind, workers)

    def destroy_node(self) -> None:
        self.commander.close()
        super().destroy_node()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = LearnerNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print(f"learner_node: invalid parameters: {error}", flush=True)
        raise SystemExit(2) from None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()


def progress_message(request: LearnRequest, progress, stage_family: str) -> LearningProgress:
    msg = LearningProgress(run_id=request.run_id, family=stage_family, method=request.method,
                           rollout_budget=request.rollout_budget)
    if progress is not None:
        msg.generation = progress.generation
        msg.rollouts_used = progress.rollouts_used
        msg.best_cost = float(progress.best_cost)
        msg.mean_cost = float(progress.mean_cost)
        msg.success_rate = float(progress.success_rate)
        msg.task_costs = [float(c) for c in progress.task_costs]
        msg.task_success = [bool(x) for x in progress.task_success]
    return msg
