"""Policy classes a learner can search: the paper's RBF+PD network and the competitors of Sec. 4.3.

Every class has its parameters as a matrix W (D x A, A = 2 actuators), so the same learners
(scratch, direct, matrix transfer) run on all of them, with the same budget accounting:

* ``rbf_pd``: the paper's network (Eqs. 1-4), :class:`tbtl_policy.core.network.RbfPdPolicy`;
* ``ella``: ELLA's linear policy on the inputs [x_t, t]: a = W^T [x, z, xdot, zdot, t, 1];
* ``rbf_ella``: RBF-ELLA: a = W^T [phi(x, z, t), xdot, zdot, 1], phi a 3 x 3 x 3 tiling of Gaussian
  RBFs over the workspace and the episode (the velocities and bias give it damping and an offset);
* ``fcnn``: a fully connected network, inputs [x, z, xdot, zdot, t] (normalised), one hidden layer
  of 8 ReLUs, linear outputs; its 66 parameters are packed as a 33 x 2 matrix.

Search spaces are scaled per row (``row_scales``) so one CMA-ES sigma fits all parameters. Only
``rbf_pd`` has rows that need repair (its PD gains). Pure core: no rclpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tbtl_policy.core.network import BASIS_COUNT, WEIGHT_ROWS, BatchRbfPdPolicy, RbfPdPolicy
from tbtl_sim.core.physics import ArmLimits
from tbtl_sim.core.tasks import EPISODE_DURATION

THETA_SCALE = 0.1  # m
GAIN_SCALES = (100.0, 10.0)  # kp (1/s^2), kd (1/s)
KP_RANGE = (1.0, 2500.0)  # 1/s^2: stable at 120 Hz with 2 substeps (kp dt^2 << 4)
KD_RANGE = (0.0, 150.0)  # 1/s: kd dt < 2
DEFAULT_GAINS = (400.0, 40.0)
ACTUATORS = 2
TILING = 3  # RBF-ELLA: RBFs per input dimension: 3^3 + 3 rows, 60 parameters (RBF+PD: 56)
HIDDEN = 8  # FCNN: hidden ReLUs
_LIMITS = ArmLimits()
# Input normalisation (metres, m/s, s) shared by the feature-based classes.
_INPUT_CENTRE = np.array([0.0, 0.0, 0.0, 0.0, EPISODE_DURATION / 2])
_INPUT_SPREAD = np.array([0.5, 0.5, 2.0, 2.0, EPISODE_DURATION / 2])


class FeaturePolicy:
    """a = W^T features(x, xdot, t) for the linear-in-features classes (ELLA, RBF-ELLA)."""

    def __init__(self, weights: np.ndarray, features: Callable[[np.ndarray, np.ndarray, float], np.ndarray]) -> None:
        self.weights = np.asarray(weights, dtype=float)
        self.features = features
        self._times = np.zeros(0)

    def start(self, times: np.ndarray) -> None:
        self._times = np.asarray(times, dtype=float)

    def act(self, tick: int, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        return self.features(position, velocity, float(self._times[tick])) @ self.weights


def ella_features(position: np.ndarray, velocity: np.ndarray, time: float) -> np.ndarray:
    """[x, z, xdot, zdot, t, 1] (SI units)."""
    return np.array([position[0], position[1], velocity[0], velocity[1], time, 1.0])


_RBF_CENTRES = np.stack(np.meshgrid(
    np.linspace(*_LIMITS.workspace_x, TILING), np.linspace(*_LIMITS.workspace_z, TILING),
    np.linspace(0.0, EPISODE_DURATION, TILING), indexing="ij"), axis=-1).reshape(-1, 3)
_RBF_WIDTHS = np.array([
    (_LIMITS.workspace_x[1] - _LIMITS.workspace_x[0]) / (TILING - 1),
    (_LIMITS.workspace_z[1] - _LIMITS.workspace_z[0]) / (TILING - 1),
    EPISODE_DURATION / (TILING - 1),
])


def rbf_tiling_features(position: np.ndarray, velocity: np.ndarray, time: float) -> np.ndarray:
    """[phi_1..phi_125(x, z, t), xdot, zdot, 1]: Gaussians one tile spacing wide."""
    u = (np.array([position[0], position[1], time]) - _RBF_CENTRES) / _RBF_WIDTHS
    phi = np.exp(-0.5 * (u * u).sum(axis=1))
    return np.concatenate([phi, [velocity[0], velocity[1], 1.0]])


class FcnnPolicy:
    """One hidden layer of ReLUs on the normalised inputs [x, z, xdot, zdot, t]; W packs its 66 parameters."""

    inputs = 5

    def __init__(self, weights: np.ndarray) -> None:
        flat = np.asarray(weights, dtype=float).ravel()
        n_in, h = self.inputs, HIDDEN
        self.w1 = flat[: n_in * h].reshape(n_in, h)
        self.b1 = flat[n_in * h: n_in * h + h]
        self.w2 = flat[n_in * h + h: n_in * h + h + h * ACTUATORS].reshape(h, ACTUATORS)
        self.b2 = flat[n_in * h + h + h * ACTUATORS:]
        self._times = np.zeros(0)

    @classmethod
    def parameter_count(cls) -> int:
        return cls.inputs * HIDDEN + HIDDEN + HIDDEN * ACTUATORS + ACTUATORS

    def start(self, times: np.ndarray) -> None:
        self._times = np.asarray(times, dtype=float)

    def forward(self, inputs: np.ndarray) -> np.ndarray:
        """Actions for normalised inputs (n x 5) -> (n x 2)."""
        return np.maximum(inputs @ self.w1 + self.b1, 0.0) @ self.w2 + self.b2

    def act(self, tick: int, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        raw = np.array([position[0], position[1], velocity[0], velocity[1], self._times[tick]])
        return self.forward(((raw - _INPUT_CENTRE) / _INPUT_SPREAD)[None])[0]


@dataclass(frozen=True)
class PolicyClass:
    """What a learner needs to know of a policy class."""

    name: str
    rows: int  # D
    row_scales: np.ndarray  # (D, 1): one search unit per row, in the row's units
    default: np.ndarray  # D x A: the policy a scratch learner starts from
    controller: Callable[[np.ndarray, float], object]  # (W, control_period) -> Controller
    gain_rows: bool = False  # rows D-2, D-1 are PD gains, repaired into stable ranges
    batch_controller: Callable[[list[np.ndarray], float], object] | None = None  # (Ws, dt) -> lanes' controller

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, ACTUATORS

    def make_controller(self, weights: np.ndarray, control_period: float):
        """The controller (``start``/``act``) running W of this class; ``ValueError`` on a wrong shape."""
        return self.controller(self._checked(weights), control_period)

    def _checked(self, weights: np.ndarray) -> np.ndarray:
        w = np.asarray(weights, dtype=float)
        if w.shape != self.shape:
            raise ValueError(f"{self.name} weights must have shape {self.shape}, got {w.shape}")
        return w

    def repair(self, weights: np.ndarray) -> tuple[np.ndarray, float]:
        """W with PD gains clipped into the stable ranges, and the squared excess in scale units."""
        w = self._checked(weights).copy()
        if not self.gain_rows:
            return w, 0.0
        raw = w[-2:].copy()
        w[-2] = np.clip(w[-2], *KP_RANGE)
        w[-1] = np.clip(w[-1], *KD_RANGE)
        excess = (raw - w[-2:]) / np.asarray(GAIN_SCALES)[:, None]
        return w, float((excess**2).sum())

    def __reduce__(self):
        """Pickled by name (its controllers are closures): a checkpoint holds the registered class."""
        return policy_class, (self.name,)

    def weight_penalty(self, weights: np.ndarray, decay: float) -> float:
        """L2 on the output weights (paper Sec. 4.1), in search units, relative to the default policy."""
        return decay * float((((weights - self.default) / self.row_scales) ** 2).sum())


def _rbf_pd_default() -> np.ndarray:
    w = np.zeros((WEIGHT_ROWS, ACTUATORS))
    w[BASIS_COUNT], w[BASIS_COUNT + 1] = DEFAULT_GAINS
    return w


def _ella_default() -> np.ndarray:
    """PD to home: a = -kp x - kd xdot."""
    w = np.zeros((6, ACTUATORS))
    w[0, 0] = w[1, 1] = -DEFAULT_GAINS[0]
    w[2, 0] = w[3, 1] = -DEFAULT_GAINS[1]
    return w


def _rbf_ella_default() -> np.ndarray:
    """Damping only (the tiling has no linear position input)."""
    w = np.zeros((TILING**3 + 3, ACTUATORS))
    w[TILING**3, 0] = w[TILING**3 + 1, 1] = -DEFAULT_GAINS[1]
    return w


def _fcnn_default() -> np.ndarray:
    """A fixed random hidden layer (He initialisation, seed 0) and zero outputs: stays at rest."""
    rng = np.random.default_rng(0)
    n_in, h = FcnnPolicy.inputs, HIDDEN
    flat = np.zeros(FcnnPolicy.parameter_count())
    flat[: n_in * h] = rng.normal(0.0, np.sqrt(2.0 / n_in), n_in * h)
    flat[n_in * h: n_in * h + h] = 0.1
    return flat.reshape(-1, ACTUATORS)


def _fcnn_scales() -> np.ndarray:
    n_in, h = FcnnPolicy.inputs, HIDDEN
    flat = np.concatenate([np.full(n_in * h + h, 0.5), np.full(h * ACTUATORS + ACTUATORS, 10.0)])
    # a row of the packed matrix holds two consecutive parameters; give the row the larger scale
    return flat.reshape(-1, ACTUATORS).max(axis=1, keepdims=True)


POLICY_CLASSES: dict[str, PolicyClass] = {
    "rbf_pd": PolicyClass(
        "rbf_pd", WEIGHT_ROWS, np.concatenate([np.full(BASIS_COUNT, THETA_SCALE), GAIN_SCALES])[:, None],
        _rbf_pd_default(), lambda w, dt: RbfPdPolicy(w, dt), gain_rows=True,
        batch_controller=lambda ws, dt: BatchRbfPdPolicy(ws, dt)),
    "ella": PolicyClass(
        "ella", 6, np.array([[20.0], [20.0], [5.0], [5.0], [2.0], [10.0]]), _ella_default(),
        lambda w, dt: FeaturePolicy(w, ella_features)),
    "rbf_ella": PolicyClass(
        "rbf_ella", TILING**3 + 3, np.concatenate([np.full(TILING**3, 10.0), [5.0, 5.0, 10.0]])[:, None],
        _rbf_ella_default(), lambda w, dt: FeaturePolicy(w, rbf_tiling_features)),
    "fcnn": PolicyClass(
        "fcnn", FcnnPolicy.parameter_count() // ACTUATORS, _fcnn_scales(), _fcnn_default(),
        lambda w, dt: FcnnPolicy(w)),
}


def policy_class(name: str) -> PolicyClass:
    """The class called ``name`` (rbf_pd, ella, rbf_ella, fcnn)."""
    try:
        return POLICY_CLASSES[name]
    except KeyError:
        raise ValueError(f"unknown policy class {name!r}; expected one of {', '.join(POLICY_CLASSES)}") from None


def normalised_inputs(positions: np.ndarray, velocities: np.ndarray, times: np.ndarray) -> np.ndarray:
    """FCNN inputs for a whole trajectory (n x 5)."""
    raw = np.column_stack([positions, velocities, times])
    return (raw - _INPUT_CENTRE) / _INPUT_SPREAD
