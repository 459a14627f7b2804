"""The competitor policy classes (Sec. 4.3) and their cloning, against hand-computed values."""

import numpy as np
import pytest

from tbtl_learner.core.cloning import clone_policy
from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.policy_classes import (
    POLICY_CLASSES,
    FcnnPolicy,
    ella_features,
    policy_class,
    rbf_tiling_features,
)
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.tasks import source_variants


def test_ella_is_linear_in_state_and_time():
    w = np.zeros((6, 2))
    w[0, 0], w[3, 1], w[4, 0], w[5, 1] = -2.0, -3.0, 0.5, 7.0
    phi = ella_features(np.array([0.1, -0.2]), np.array([0.3, 0.4]), 2.0)
    assert phi.tolist() == [0.1, -0.2, 0.3, 0.4, 2.0, 1.0]
    assert np.allclose(phi @ w, [-2.0 * 0.1 + 0.5 * 2.0, -3.0 * 0.4 + 7.0])


def test_rbf_tiling_is_one_at_a_centre_and_has_27_bumps():
    """3 x 3 x 3 bumps and (xdot, zdot, 1): 30 rows, 60 parameters, near RBF+PD's 56 (the paper: "similar")."""
    phi = rbf_tiling_features(np.array([-0.7, -0.5]), np.array([1.0, 2.0]), 0.0)  # the first centre
    assert phi.shape == (30,) and phi[0] == 1.0 and phi[-3:].tolist() == [1.0, 2.0, 1.0]
    # the neighbour one tile away in x: exp(-1/2)
    assert phi[9] == pytest.approx(np.exp(-0.5))


def test_fcnn_forward_by_hand():
    n = FcnnPolicy.parameter_count()
    assert n == 5 * 8 + 8 + 8 * 2 + 2 == 66
    flat = np.zeros(n)
    flat[0] = 2.0  # w1[0, 0]: hidden 0 = 2 * input 0
    flat[40] = -1.0  # b1[0]
    flat[48] = 3.0  # w2[0, 0]
    flat[64:66] = [0.5, -0.25]  # b2
    net = FcnnPolicy(flat.reshape(-1, 2))
    out = net.forward(np.array([[1.5, 0, 0, 0, 0], [0.2, 0, 0, 0, 0]]))
    # relu(2 * 1.5 - 1) = 2 -> 3 * 2 + 0.5; relu(0.4 - 1) = 0 -> 0.5
    assert np.allclose(out, [[6.5, -0.25], [0.5, -0.25]])


def test_unknown_class_and_wrong_shape_are_refused():
    with pytest.raises(ValueError, match="unknown policy class"):
        policy_class("lstm")
    with pytest.raises(ValueError, match="shape"):
        POLICY_CLASSES["ella"].repair(np.zeros((28, 2)))


def test_cloning_a_linear_policy_recovers_its_behaviour():
    """ELLA and RBF-ELLA cloned from an RBF+PD reach reach the target too (ELLA is a PD to a point)."""
    rollout = InProcessRollout()
    variant = source_variants("reach")[0]
    w = imitation_policy(variant, rollout.world)
    clone = clone_policy("ella", rollout, variant, w)
    assert rollout(variant, w).result.success
    assert rollout(variant, clone, policy="ella").result.success
    assert rollout(variant, clone_policy("rbf_ella", rollout, variant, w), policy="rbf_ella").result.success
    rollout.close()
