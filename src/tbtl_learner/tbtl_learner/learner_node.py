"""learner_node (first part): drives episodes over ROS through the EpisodeCommander.

What it does now: with ``episodes_on_start`` > 0 it imitates computed demonstrations of the first
source variants of ``family`` (``tbtl_learner.demonstrations``), runs each fitted policy as an
episode over ROS (reset_task, set_policy, run_episode on the sim and policy nodes under the same
namespace), logs the results, and with ``record_best`` writes the best episode as a rosbag2 bag.
The Learn action (CMA-ES, latent skills, transfer) comes on top of the same commander.

The work runs in a thread of its own, never inside a callback.
"""

from __future__ import annotations

import threading

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from tbtl_learner.bags import write_episode_bag
from tbtl_learner.commander import EpisodeCommander, EpisodeError
from tbtl_learner.demonstrations import demonstrate, fit_theta
from tbtl_learner.rollout import InProcessRollout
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
        self.done = threading.Event()
        self.worker = threading.Thread(target=self._start_up_episodes, daemon=True)
        self.worker.start()

    def _start_up_episodes(self) -> None:
        try:
            if self.episodes_on_start == 0:
                return
            self.commander.wait_for_servers(float(self.get_parameter("server_timeout").value))
            world = ArmWorld()
            best = None
            for i, variant in enumerate(source_variants(self.family, self.episodes_on_start)):
                demo = demonstrate(variant, world, seed=i) if self.family in ("bic", "cast") else demonstrate(variant, world)
                weights = fit_theta(demo, world.config)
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

    def destroy_node(self) -> None:
        self.commander.close()
        super().destroy_node()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = LearnerNode()
        executor = SingleThreadedExecutor()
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
