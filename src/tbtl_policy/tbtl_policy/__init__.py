"""RBF+PD policy network of the paper (Eqs. 1-4) and the fixed-rate policy node."""
