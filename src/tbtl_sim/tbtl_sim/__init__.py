"""pybullet simulation of a 2-D end-effector and the four skill families (reach, throw, ball-in-cup, casting), and the sim node."""
