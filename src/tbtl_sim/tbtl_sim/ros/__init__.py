"""The sim node and its message translation (rclpy); imports tbtl_sim.core, never the reverse."""
