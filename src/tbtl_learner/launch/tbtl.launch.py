"""Launch the whole system (sim_node, policy_node, learner_node in /tbtl) with one parameter file."""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    params = LaunchConfiguration("params_file")
    nodes = [Node(package=pkg, executable=exe, namespace="tbtl", output="screen", parameters=[params])
             for pkg, exe in (("tbtl_sim", "sim_node"), ("tbtl_policy", "policy_node"),
                              ("tbtl_learner", "learner_node"))]
    return LaunchDescription([
        DeclareLaunchArgument("params_file", description="ROS 2 parameter file, e.g. config/tbtl.yaml"),
        *nodes,
    ])
