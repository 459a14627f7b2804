"""pybullet world of a 2-D end-effector, the four skill families and the sim node."""
