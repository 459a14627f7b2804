"""RBF+PD policy network of the paper, Sec. 3.1, Eqs. (1)-(4). Pure numpy, no rclpy.

Per actuator i (0 = x horizontal, 1 = z vertical), with observed state x^o = [position, velocity]
in the ``tbtl_home`` frame (origin at the end-effector's start position):

* Eq. (1) ``phi_n(t) = exp(-(t - mu_n)^2 / (2 sigma^2)) / (sqrt(2 pi) sigma)`` (the paper's
  exponent lacks its minus sign; the Gaussian is meant),
* Eq. (2) desired position ``x_d = Theta_i Phi(t)``,
* Eq. (3) desired velocity by the central difference ``(x_d(t+dt) - x_d(t-dt)) / (2 dt)``,
  evaluated analytically at ``t +- dt``,
* Eq. (4) ``a = Psi_i (x^d - x^o) = kp (x_d - x) + kd (xdot_d - xdot)``.

The weights of one task are ``W`` in ``R^{D x A}`` with ``D = N + 2``: rows ``0..N-1`` are
``Theta`` (m), row ``N`` the proportional gain ``kp`` (1/s^2), row ``N+1`` the derivative gain
``kd`` (1/s); column ``i`` is actuator ``i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

BASIS_COUNT = 26  # N
ACTUATOR_COUNT = 2  # A
PD_DIM = 2  # dim(x): [position, velocity]
WEIGHT_ROWS = BASIS_COUNT + PD_DIM  # D = 28


def libm_exp(x: np.ndarray) -> np.ndarray:
    """exp, element by element, from the C library (``math.exp``) rather than numpy: numpy has a vectorised exp of
    its own for AVX-512 machines, which need not round as the C library does, and the policy's plan, and so every
    rollout, would then depend on the CPU it ran on (the golden episodes, recorded on such machines, were reproduced
    on an AVX2 one only to 3e-11). Where numpy has no such kernel, as on AVX2 machines, its exp is the C library's:
    the same bits."""
    a = np.asarray(x, dtype=float)
    return np.fromiter(map(math.exp, a.ravel().tolist()), dtype=float, count=a.size).reshape(a.shape)


@dataclass(frozen=True)
class RbfBasis:
    """Gaussian RBFs of Eq. (1), centres evenly spaced on [first_centre, last_centre] (s)."""

    count: int = BASIS_COUNT
    first_centre: float = 0.0  # s
    last_centre: float = 5.0  # s
    width: float = 0.6  # s, sigma

    def __post_init__(self) -> None:
        if self.count < 1:
            raise ValueError(f"basis count must be >= 1, got {self.count}")
        if not (np.isfinite(self.width) and self.width > 0):
            raise ValueError(f"basis width (sigma) must be a positive finite number of seconds, got {self.width}")
        if not (np.isfinite(self.first_centre) and np.isfinite(self.last_centre)):
            raise ValueError("basis centres must be finite")
        if self.count > 1 and not self.last_centre > self.first_centre:
            raise ValueError(
                f"last basis centre ({self.last_centre} s) must exceed the first ({self.first_centre} s)"
            )

    @cached_property
    def centres(self) -> np.ndarray:
        """mu_n (s), shape (N,)."""
        return np.linspace(self.first_centre, self.last_centre, self.count)

    @cached_property
    def _scale(self) -> float:
        return float(np.sqrt(2.0 * np.pi) * self.width)

    def __call__(self, times: np.ndarray | float) -> np.ndarray:
        """Phi(t) of Eq. (1), shape ``(len(times), N)`` (or ``(N,)`` for a scalar t)."""
        t = np.asarray(times, dtype=float)
        z = (t[..., None] - self.centres) / self.width
        return libm_exp(-0.5 * z * z) / self._scale


DEFAULT_BASIS = RbfBasis()


def validate_weights(weights: np.ndarray, basis_count: int = BASIS_COUNT) -> np.ndarray:
    """Return ``weights`` as a float (D x A) array, or raise ``ValueError`` naming what is wrong."""
    w = np.asarray(weights, dtype=float)
    expected = (basis_count + PD_DIM, ACTUATOR_COUNT)
    if w.shape != expected:
        raise ValueError(
            f"policy weights W must have shape {expected} (N + 2 rows = {basis_count} RBF weights + kp + kd, "
            f"one column per actuator), got {w.shape}"
        )
    bad = ~np.isfinite(w)
    if bad.any():
        row, col = (int(i) for i in np.argwhere(bad)[0])
        what = "theta" if row < basis_count else ("kp" if row == basis_count else "kd")
        raise ValueError(
            f"policy weights W contain {int(bad.sum())} non-finite value(s); first at row {row} ({what}), "
            f"actuator {col}: {w[row, col]}"
        )
    return w


def weights_to_vector(weights: np.ndarray) -> np.ndarray:
    """Flatten W actuator by actuator: ``[w_0; w_1]`` with ``w_i = [Theta_i, Psi_i]`` (length D*A)."""
    return validate_weights(weights).T.reshape(-1).copy()


def vector_to_weights(vector: np.ndarray, basis_count: int = BASIS_COUNT) -> np.ndarray:
    """Inverse of :func:`weights_to_vector`."""
    v = np.asarray(vector, dtype=float)
    rows = basis_count + PD_DIM
    if v.shape != (rows * ACTUATOR_COUNT,):
        raise ValueError(f"policy parameter vector must have shape ({rows * ACTUATOR_COUNT},), got {v.shape}")
    return validate_weights(v.reshape(ACTUATOR_COUNT, rows).T, basis_count)


def weights_to_message_fields(weights: np.ndarray, control_period: float, basis: RbfBasis = DEFAULT_BASIS) -> dict:
    """Fields of ``tbtl_msgs/PolicyWeights`` for W (theta N x A and psi 2 x A, both row-major)."""
    w = validate_weights(weights, basis.count)
    return {
        "basis_count": basis.count,
        "actuator_count": ACTUATOR_COUNT,
        "theta": w[: basis.count].reshape(-1).tolist(),
        "psi": w[basis.count :].reshape(-1).tolist(),
        "basis_first_centre": float(basis.first_centre),
        "basis_last_centre": float(basis.last_centre),
        "basis_width": float(basis.width),
        "control_period": float(control_period),
    }


@dataclass(frozen=True)
class PolicySpec:
    """What a ``tbtl_msgs/PolicyWeights`` message describes, validated."""

    weights: np.ndarray  # D x A
    basis: RbfBasis
    control_period: float  # s


def weights_from_message_fields(
    basis_count: int,
    actuator_count: int,
    theta,
    psi,
    basis_first_centre: float,
    basis_last_centre: float,
    basis_width: float,
    control_period: float,
) -> PolicySpec:
    """Validate the fields of a ``PolicyWeights`` message; raise ``ValueError`` naming the bad field."""
    if actuator_count != ACTUATOR_COUNT:
        raise ValueError(f"actuator_count must be {ACTUATOR_COUNT}, got {actuator_count}")
    if basis_count < 1 or basis_count > 10_000:
        raise ValueError(f"basis_count must be in 1..10000, got {basis_count}")
    theta = np.asarray(theta, dtype=float)
    psi = np.asarray(psi, dtype=float)
    if theta.size != basis_count * actuator_count:
        raise ValueError(
            f"theta must hold basis_count x actuator_count = {basis_count * actuator_count} values, got {theta.size}"
        )
    if psi.size != PD_DIM * actuator_count:
        raise ValueError(f"psi must hold 2 x actuator_count = {PD_DIM * actuator_count} values, got {psi.size}")
    if not (np.isfinite(control_period) and control_period > 0):
        raise ValueError(f"control_period must be a positive number of seconds, got {control_period}")
    basis = RbfBasis(int(basis_count), float(basis_first_centre), float(basis_last_centre), float(basis_width))
    weights = np.vstack([theta.reshape(basis_count, actuator_count), psi.reshape(PD_DIM, actuator_count)])
    return PolicySpec(validate_weights(weights, basis_count), basis, float(control_period))


@lru_cache(maxsize=16)
def _basis_rows(basis: RbfBasis, dt: float, times: bytes) -> np.ndarray:
    """(N, 2S), read-only: Phi(t) of Eq. (1) and Phi(t + dt) - Phi(t - dt) of Eq. (3) at the S float64 ``times``,
    one basis call for the three; cached, since every episode of a length has the same tick times."""
    t = np.frombuffer(times)
    phi, phi_ahead, phi_behind = basis(np.stack([t, t + dt, t - dt])).reshape(3, len(t), -1)
    rows = np.ascontiguousarray(np.concatenate([phi, phi_ahead - phi_behind]).T)
    rows.flags.writeable = False
    return rows


class RbfPdPolicy:
    """The policy network for one task: W (D x A), a basis and the control period dt of Eq. (3).

    Call :meth:`start` with the episode's tick times to precompute the feed-forward part
    (x_d and xdot_d for every tick, vectorised); then :meth:`act` is only Eq. (4).
    :meth:`action_at` evaluates everything for one arbitrary time (for a real-time node).
    """

    def __init__(self, weights: np.ndarray, control_period: float, basis: RbfBasis = DEFAULT_BASIS) -> None:
        if not (np.isfinite(control_period) and control_period > 0):
            raise ValueError(f"control_period must be a positive number of seconds, got {control_period}")
        w = validate_weights(weights, basis.count)
        self.weights = w
        self.basis = basis
        self.control_period = float(control_period)
        self.theta = w[: basis.count]  # N x A, m
        self.kp = w[basis.count].copy()  # (A,), 1/s^2
        self.kd = w[basis.count + 1].copy()  # (A,), 1/s
        self._theta_by_actuator = self.theta.T.copy()  # (A, N)
        self._desired_position = np.zeros((0, ACTUATOR_COUNT))
        self._desired_velocity = np.zeros((0, ACTUATOR_COUNT))

    def desired(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x_d (Eq. 2) and xdot_d (Eq. 3) at ``times``, each of shape (len(times), A)."""
        t = np.asarray(times, dtype=float)
        dt = self.control_period
        # One weighted sum of the basis rows for Eqs. (2) and (3), summed basis function
        # by basis function in order n = 1..N (vectorised over the rows): a row's value then does not depend on how
        # many rows are computed at once, so the per-tick evaluation of a node (action_at) equals the precomputed
        # episode plan (start/act) bit for bit. (The same sums as numpy's reduction over the last axis of the
        # broadcast product made before, which laid the product out with N outermost; with the cached basis rows a
        # 600-tick plan takes 0.15 ms instead of 2.1.)
        rows = _basis_rows(self.basis, dt, t.tobytes())  # (N, 2S)
        products = self._theta_by_actuator[:, :, None] * rows[None]  # (A, N, 2S)
        sums = products[:, 0].copy()
        for n in range(1, products.shape[1]):
            sums += products[:, n]
        return sums[:, : len(t)].T, sums[:, len(t):].T / (2.0 * dt)

    def start(self, times: np.ndarray) -> None:
        """Precompute the feed-forward plan for an episode whose tick k happens at ``times[k]``."""
        self._desired_position, self._desired_velocity = self.desired(times)

    def act(self, tick: int, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Eq. (4) at precomputed tick ``tick``: acceleration command (m/s^2) per actuator."""
        return self.kp * (self._desired_position[tick] - position) + self.kd * (
            self._desired_velocity[tick] - velocity
        )

    def tracking_plan(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(kp, kd, x_d, xdot_d) of the started episode, x_d and xdot_d (ticks, A): :meth:`act` is
        ``kp * (x_d[tick] - position) + kd * (xdot_d[tick] - velocity)`` (for ``ArmWorld.track``)."""
        return self.kp, self.kd, self._desired_position, self._desired_velocity

    def action_at(self, time: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Eqs. (1)-(4) at one time ``time`` (s), without a precomputed plan."""
        x_d, v_d = self.desired(np.array([time]))
        return self.kp * (x_d[0] - position) + self.kd * (v_d[0] - velocity)


class BatchRbfPdPolicy:
    """B policy networks at once, for the batched episode runner (``tbtl_sim.core.batch``): ``act`` takes and
    returns one row per lane. Each lane's desired path comes from its own :class:`RbfPdPolicy` and Eq. (4) is
    the same element-wise arithmetic, so each lane's command equals the single network's bit for bit. Rows
    past the B policies (idle lanes of a larger batch world) get zero acceleration."""

    def __init__(self, weights: list[np.ndarray], control_period: float, basis: RbfBasis = DEFAULT_BASIS) -> None:
        self.policies = [RbfPdPolicy(w, control_period, basis) for w in weights]
        if not self.policies:
            raise ValueError("a batch needs at least one policy")
        self.kp = np.array([p.kp for p in self.policies])  # (B, A)
        self.kd = np.array([p.kd for p in self.policies])
        self._desired_position = np.zeros((0, len(self.policies), ACTUATOR_COUNT))
        self._desired_velocity = np.zeros((0, len(self.policies), ACTUATOR_COUNT))

    def start(self, times: np.ndarray) -> None:
        """Every lane's feed-forward plan (Eqs. 2-3) for ticks at ``times``: (S, B, A)."""
        plans = [p.desired(times) for p in self.policies]
        self._desired_position = np.stack([x for x, _ in plans], axis=1)
        self._desired_velocity = np.stack([v for _, v in plans], axis=1)

    def act(self, tick: int, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Eq. (4) for every lane at tick ``tick``: (rows, A) commands for (rows, A) observed states."""
        b = len(self.policies)
        out = np.zeros((len(positions), ACTUATOR_COUNT))
        out[:b] = self.kp * (self._desired_position[tick] - positions[:b]) + self.kd * (
            self._desired_velocity[tick] - velocities[:b])
        return out
