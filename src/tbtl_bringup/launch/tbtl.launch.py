"""Launch the whole system (sim_node, policy_node, learner_node in /tbtl) with one parameter file.

    ros2 launch tbtl_bringup tbtl.launch.py                       # the shipped config/tbtl.yaml
    ros2 launch tbtl_bringup tbtl.launch.py params_file:=my.yaml  # another one
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

NODES = (("tbtl_sim", "sim_node"), ("tbtl_policy", "policy_node"), ("tbtl_learner", "learner_node"))


def generate_launch_description() -> LaunchDescription:
    params = LaunchConfiguration("params_file")
    default = PathJoinSubstitution([FindPackageShare("tbtl_bringup"), "config", "tbtl.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default,
                              description="ROS 2 parameter file (default: tbtl_bringup's config/tbtl.yaml)"),
        *(Node(package=pkg, executable=exe, namespace="tbtl", output="screen", parameters=[params])
          for pkg, exe in NODES),
    ])
