"""Pure core of the policy (no rclpy): the RBF+PD network of paper Eqs. (1)-(4)."""
