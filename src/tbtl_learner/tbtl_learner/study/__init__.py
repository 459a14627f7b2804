"""The study of the paper's experiments (Secs. 4.2-4.4): schema, transfer, curriculum, validation over ROS, report.
Imports the core (and, for the ROS validation, tbtl_learner.ros); runtime code never imports it."""
