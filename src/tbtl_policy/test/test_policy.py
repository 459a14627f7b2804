"""Policy network, paper Eqs. (1)-(4), against values computed by hand."""

import math

import numpy as np
import pytest

from tbtl_policy.core.network import (
    RbfBasis,
    RbfPdPolicy,
    libm_exp,
    validate_weights,
    vector_to_weights,
    weights_from_message_fields,
    weights_to_message_fields,
    weights_to_vector,
)

DT = 1.0 / 120.0


def hand_phi(t: float, n: int) -> float:
    mu = 5.0 * n / 25.0  # 26 centres evenly on [0, 5] s
    return math.exp(-((t - mu) ** 2) / (2 * 0.6**2)) / (math.sqrt(2 * math.pi) * 0.6)


def example_weights() -> np.ndarray:
    w = np.zeros((28, 2))
    w[3, 0], w[7, 0], w[12, 1] = 0.2, -0.1, 0.3
    w[26] = [100.0, 50.0]  # kp
    w[27] = [20.0, 10.0]  # kd
    return w


def test_basis_matches_eq1():
    basis = RbfBasis()
    assert basis.centres[0] == 0.0 and basis.centres[-1] == 5.0 and len(basis.centres) == 26
    for t in (0.0, 0.37, 2.5, 4.99):
        phi = basis(t)
        for n in (0, 3, 12, 25):
            assert phi[n] == pytest.approx(hand_phi(t, n), rel=1e-12)


def test_the_basis_takes_exp_from_the_c_library_so_its_bits_do_not_depend_on_the_cpu():
    """Eq. (1)'s exp is math.exp element by element (numpy's AVX-512 exp need not round the same), at any shape."""
    basis = RbfBasis()
    t = np.linspace(-1.0, 6.0, 707).reshape(7, 101)
    z = (t[..., None] - basis.centres) / basis.width
    exponent = -0.5 * z * z
    by_hand = np.array([math.exp(v) for v in exponent.ravel().tolist()]).reshape(exponent.shape)
    assert libm_exp(exponent).shape == (7, 101, 26) and np.array_equal(libm_exp(exponent), by_hand)
    assert np.array_equal(basis(t), by_hand / (math.sqrt(2.0 * math.pi) * 0.6))
    assert libm_exp(np.float64(-1.0)).shape == () and libm_exp(np.float64(-1.0)) == math.exp(-1.0)


@pytest.mark.parametrize("t, position, velocity", [(0.0, (0.0, 0.0), (0.0, 0.0)),
                                                   (0.9, (0.05, -0.02), (0.3, 0.1)),
                                                   (2.4, (-0.1, 0.2), (-0.5, 0.0))])
def test_action_matches_eqs_2_to_4(t, position, velocity):
    w = example_weights()
    x_d = [0.2 * hand_phi(t, 3) - 0.1 * hand_phi(t, 7), 0.3 * hand_phi(t, 12)]
    x_d_plus = [0.2 * hand_phi(t + DT, 3) - 0.1 * hand_phi(t + DT, 7), 0.3 * hand_phi(t + DT, 12)]
    x_d_minus = [0.2 * hand_phi(t - DT, 3) - 0.1 * hand_phi(t - DT, 7), 0.3 * hand_phi(t - DT, 12)]
    v_d = [(x_d_plus[i] - x_d_minus[i]) / (2 * DT) for i in range(2)]
    expected = [w[26, i] * (x_d[i] - position[i]) + w[27, i] * (v_d[i] - velocity[i]) for i in range(2)]
    policy = RbfPdPolicy(w, DT)
    assert policy.action_at(t, np.array(position), np.array(velocity)) == pytest.approx(expected, rel=1e-10)
    # The precomputed (vectorised) feed-forward gives the same action at the same tick.
    times = np.array([0.0, t, 3.0])
    policy.start(times)
    assert policy.act(1, np.array(position), np.array(velocity)) == pytest.approx(expected, rel=1e-10)


def test_vector_and_message_round_trips():
    w = example_weights()
    v = weights_to_vector(w)
    assert v.shape == (56,)
    assert v[3] == 0.2 and v[26] == 100.0 and v[28 + 12] == 0.3  # actuator-major: [w_0; w_1]
    assert np.array_equal(vector_to_weights(v), w)
    fields = weights_to_message_fields(w, DT)
    spec = weights_from_message_fields(**fields)
    assert np.array_equal(spec.weights, w) and spec.control_period == DT and spec.basis == RbfBasis()


def test_bad_weights_name_the_problem():
    with pytest.raises(ValueError, match=r"shape \(28, 2\).*got \(28, 3\)"):
        validate_weights(np.zeros((28, 3)))
    w = example_weights()
    w[27, 1] = np.nan
    with pytest.raises(ValueError, match=r"row 27 \(kd\), actuator 1"):
        RbfPdPolicy(w, DT)
    w = example_weights()
    w[5, 0] = np.inf
    with pytest.raises(ValueError, match=r"row 5 \(theta\)"):
        weights_to_vector(w)
    with pytest.raises(ValueError, match="shape"):
        vector_to_weights(np.zeros(55))
    with pytest.raises(ValueError, match="control_period"):
        RbfPdPolicy(example_weights(), 0.0)
    fields = weights_to_message_fields(example_weights(), DT)
    with pytest.raises(ValueError, match="theta must hold .* = 52 values, got 51"):
        weights_from_message_fields(**{**fields, "theta": fields["theta"][:-1]})
    with pytest.raises(ValueError, match="basis width"):
        weights_from_message_fields(**{**fields, "basis_width": -1.0})
    with pytest.raises(ValueError, match="actuator_count"):
        weights_from_message_fields(**{**fields, "actuator_count": 3})


def test_per_tick_evaluation_equals_the_episode_plan_bit_for_bit():
    """What a node computes tick by tick equals what the in-process rollout precomputes."""
    rng = np.random.default_rng(7)
    w = np.vstack([rng.normal(0.0, 0.3, (26, 2)), [[300.0, 250.0], [30.0, 25.0]]])
    policy = RbfPdPolicy(w, DT)
    times = np.arange(600) * DT
    policy.start(times)
    for k in range(0, 600, 7):
        x, v = rng.normal(size=2), rng.normal(size=2)
        assert np.array_equal(policy.act(k, x, v), policy.action_at(times[k], x, v))
