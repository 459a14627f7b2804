"""Demonstrations and the least-squares imitation fit of Theta."""

import numpy as np
import pytest

from tbtl_learner.core.demonstrations import (
    IMITATION_GAINS,
    Demonstration,
    closed_loop_response,
    demonstrate,
    fit_theta,
    fit_theta_open_loop,
    replay,
)
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.physics import ArmWorld
from tbtl_sim.core.tasks import source_variants


@pytest.fixture(scope="module")
def world():
    with ArmWorld() as w:
        yield w


@pytest.fixture(scope="module")
def rollout():
    return InProcessRollout()


def test_closed_loop_response_is_the_rollout(world, rollout):
    """x = M Theta holds for the real world while no limit is hit."""
    rng = np.random.default_rng(0)
    theta = rng.normal(0.0, 0.02, (26, 2))
    w = np.vstack([theta, np.full((1, 2), IMITATION_GAINS[0]), np.full((1, 2), IMITATION_GAINS[1])])
    ep = rollout(source_variants("reach", 1)[0], w)
    M_x, _ = closed_loop_response(world.config, ep.trajectory.times, IMITATION_GAINS)
    assert M_x @ theta == pytest.approx(ep.trajectory.ee_position, abs=1e-9)


def test_fit_recovers_a_path_the_policy_can_make(world, rollout):
    variant = source_variants("reach", 1)[0]
    theta = np.random.default_rng(1).normal(0.0, 0.02, (26, 2))
    w = np.vstack([theta, np.full((1, 2), IMITATION_GAINS[0]), np.full((1, 2), IMITATION_GAINS[1])])
    traj = rollout(variant, w).trajectory
    demo = Demonstration(variant, traj.times, traj.ee_position, traj.ee_velocity, np.zeros_like(traj.ee_position))
    fitted = fit_theta(demo, world.config, ridge=1e-12)
    refit = rollout(variant, fitted).trajectory
    assert np.max(np.abs(refit.ee_position - traj.ee_position)) < 1e-4
    assert fit_theta_open_loop(demo).shape == (28, 2)


@pytest.mark.parametrize("family", ["reach", "throw", "bic"])
def test_imitation_of_demonstrations_succeeds(world, rollout, family):
    for i, variant in enumerate(source_variants(family, 2)):
        demo = demonstrate(variant, world, seed=i)
        if family != "bic":  # the analytic demonstrations succeed when replayed
            assert replay(world, demo).result.success
        assert rollout(variant, fit_theta(demo, world.config)).result.success
