"""Pure core of the simulator (no rclpy, no matplotlib): the pybullet world, the skill families, episodes and costs."""
