"""The `tbtl` command (topics, echo, hz, record, bag info): ros2cli and rosbag2 for a PyPI install."""
