"""The ROS side of the learner: the episode commander, the evaluator over ROS, node processes, rosbag2 bags and
the learner node.
Imports tbtl_learner.core (and the evaluator factory), never tbtl_learner.study, tools or the main job."""
