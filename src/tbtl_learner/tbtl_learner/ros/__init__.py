"""The learner's adapters above the core: the episode commander, the evaluator over ROS, the evaluator factory
(``make_evaluator``, the one place that knows every evaluator: it imports Ray and rclpy only for theirs), node
processes, rosbag2 bags and the learner node. Imports tbtl_learner.core and tbtl_learner.engines, never
tbtl_learner.study, tools or the main job."""
