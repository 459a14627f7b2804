"""The fixed-rate policy node (rclpy); imports tbtl_policy.core, never the reverse."""
