"""Computed demonstrations per skill family, and imitation: a least-squares fit of Theta.

The paper learns its source tasks "with supervised demonstration" (Sec. 4.2). We have no
human demonstrator, so a demonstration is an end-effector path computed by a documented
procedure and replayed kinematically (feed-forward acceleration plus a stiff PD tracker, within
the arm's limits) in the same pybullet world:

Each family names its procedure (``SkillFamily.demonstration``, looked up in ``PROCEDURES``):

* ``minimum_jerk`` (reach): a minimum-jerk move from home to the target in ``REACH_MOVE_TIME``, then hold;
* ``ballistic`` (throw): analytic ballistics. A quintic path from rest at home to the release point
  ``THROW_RELEASE_POINT`` at the fixed release time, arriving with the 45-degree launch velocity
  that lands the ball on the basket's centre, then a quintic stop; the launch speed is corrected
  by a few secant steps on the replayed miss (the ball leaves the end-effector at a physics
  substep, not exactly at the release time);
* ``via_points`` (bic, cast): optimised. The path is a cubic Hermite spline through ``VIA_POINT_COUNT`` via
  points (every ``VIA_POINT_SPACING`` s, then hold), started from the family's ``swing_start``, and
  pycma searches the via points. A candidate path is judged by the rollout of its imitation (the
  fit below is a fixed linear map, so that costs one rollout), with the family's cost plus a
  shaping term while the ball stays below the rim; the search stops at the first success. The
  demonstration is then a path the policy class can reproduce, even where its own kinematic
  replay misses (the main job reports both).

Imitation fits Theta so that the *closed loop* of the PD law (fixed ``IMITATION_GAINS``) with the
ideal-IK end-effector reproduces the demonstrated path in least squares: without limits the
closed loop is linear in Theta, so its tick-by-tick response to each basis function is computed
once and the fit is a ridge-regularised linear least-squares problem. :func:`fit_theta_open_loop`
is the plain fit of ``Theta Phi(t)`` to the path, for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass

import cma
import numpy as np

from tbtl_policy.core.network import DEFAULT_BASIS, RbfBasis, RbfPdPolicy
from tbtl_sim.core.episode import Episode, run_episode
from tbtl_sim.core.physics import BALL_RADIUS, GRAVITY, ArmWorld, PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION, TaskVariant

REACH_MOVE_TIME = 1.0  # s
THROW_RELEASE_POINT = (0.0, 0.2)  # m, tbtl_home
THROW_STOP_TIME = 0.6  # s, after release
VIA_POINT_COUNT = 8
VIA_POINT_SPACING = 0.15  # s
IMITATION_GAINS = (400.0, 40.0)  # kp (1/s^2), kd (1/s): critically damped at 20 rad/s
RELEASE_WINDOW = 0.1  # s
RELEASE_EMPHASIS = 1000.0
TRACKING_GAINS = (900.0, 60.0)  # kp, kd of the demonstration replay (with feed-forward)


@dataclass(frozen=True)
class Demonstration:
    """An end-effector path sampled at the control ticks (tbtl_home frame)."""

    variant: TaskVariant
    times: np.ndarray  # (S+1,) s
    position: np.ndarray  # (S+1, 2) m
    velocity: np.ndarray  # (S+1, 2) m/s
    acceleration: np.ndarray  # (S+1, 2) m/s^2


class TrackingController:
    """Replays a demonstration: feed-forward acceleration plus a stiff PD on the path."""

    def __init__(self, demonstration: Demonstration, gains: tuple[float, float] = TRACKING_GAINS) -> None:
        self.demo = demonstration
        self.kp, self.kd = gains

    def start(self, times: np.ndarray) -> None:
        if len(times) > len(self.demo.times):
            raise ValueError("the demonstration is shorter than the episode")

    def act(self, tick: int, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        d = self.demo
        return d.acceleration[tick] + self.kp * (d.position[tick] - position) + self.kd * (d.velocity[tick] - velocity)


# ----------------------------------------------------------------------------------- paths
def _quintic(t: np.ndarray, t0: float, t1: float, start, end) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic from (p, v, a) = start at t0 to end at t1, per axis: p, v, a at t, held at the ends outside [t0, t1]."""
    T = t1 - t0
    s = np.clip(t - t0, 0.0, T)[:, None]
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in start)
    p1, v1, a1 = (np.asarray(x, dtype=float) for x in end)
    # Solve for c3, c4, c5 of p(s) = p0 + v0 s + a0/2 s^2 + c3 s^3 + c4 s^4 + c5 s^5.
    A = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    rhs = np.stack([p1 - p0 - v0 * T - a0 / 2 * T**2, v1 - v0 - a0 * T, a1 - a0])
    c3, c4, c5 = np.linalg.solve(A, rhs)
    p = p0 + v0 * s + a0 / 2 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5
    v = v0 + a0 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4
    a = a0 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3
    return p, v, a


def _hermite_path(times: np.ndarray, via_points: np.ndarray, spacing: float):
    """Cubic Hermite (Catmull-Rom) spline from rest at 0 through via points every ``spacing`` s, then hold."""
    knots = np.vstack([np.zeros((1, 2)), via_points])  # (M+1, 2), knot j at j * spacing
    m = len(knots)
    tangents = np.zeros_like(knots)
    tangents[1:-1] = (knots[2:] - knots[:-2]) / (2 * spacing)
    u = np.clip(times / spacing, 0.0, m - 1 - 1e-12)
    j = np.floor(u).astype(int)
    s = (u - j)[:, None]
    p0, p1 = knots[j], knots[j + 1]
    m0, m1 = tangents[j] * spacing, tangents[j + 1] * spacing
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    p = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
    dh00, dh10, dh01, dh11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    v = (dh00 * p0 + dh10 * m0 + dh01 * p1 + dh11 * m1) / spacing
    ddh00, ddh10, ddh01, ddh11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    a = (ddh00 * p0 + ddh10 * m0 + ddh01 * p1 + ddh11 * m1) / spacing**2
    hold = (times >= (m - 1) * spacing)[:, None]
    return np.where(hold, knots[-1], p), np.where(hold, 0.0, v), np.where(hold, 0.0, a)


def _times(config: PhysicsConfig, duration: float) -> np.ndarray:
    return np.arange(int(round(duration / config.control_period)) + 1) * config.control_period


def reach_demonstration(variant: TaskVariant, config: PhysicsConfig, duration: float = EPISODE_DURATION) -> Demonstration:
    t = _times(config, duration)
    target = np.asarray(variant.target())
    p, v, a = _quintic(t, 0.0, REACH_MOVE_TIME, (np.zeros(2),) * 3, (target, np.zeros(2), np.zeros(2)))
    return Demonstration(variant, t, p, v, a)


def _throw_path(variant: TaskVariant, config: PhysicsConfig, duration: float, speed_scale: float) -> Demonstration:
    t = _times(config, duration)
    spec = variant.spec
    release = np.asarray(THROW_RELEASE_POINT)
    basket_x, basket_z = variant.target()
    dx = basket_x - release[0]
    dz = basket_z + spec.cup.depth - release[1]
    flight = np.sqrt(2.0 * (dx - dz) / GRAVITY)  # 45-degree launch: dz = dx - g T^2 / 2
    speed = speed_scale * dx / (flight * np.cos(np.pi / 4))
    v_release = speed * np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
    t_r = spec.release_time
    stop = release + v_release * THROW_STOP_TIME / 2
    p1, v1, a1 = _quintic(t, 0.0, t_r, (np.zeros(2),) * 3, (release, v_release, np.zeros(2)))
    p2, v2, a2 = _quintic(t, t_r, t_r + THROW_STOP_TIME, (release, v_release, np.zeros(2)), (stop, np.zeros(2), np.zeros(2)))
    before = (t < t_r)[:, None]
    return Demonstration(variant, t, np.where(before, p1, p2), np.where(before, v1, v2), np.where(before, a1, a2))


def replay(world: ArmWorld, demo: Demonstration, duration: float = EPISODE_DURATION) -> Episode:
    """Run the demonstration kinematically in ``world``."""
    return run_episode(world, demo.variant, TrackingController(demo), duration)


def throw_demonstration(
    variant: TaskVariant, world: ArmWorld, duration: float = EPISODE_DURATION, iterations: int = 6
) -> Demonstration:
    """Analytic 45-degree throw, launch speed corrected by secant steps on the replayed miss."""

    def signed_miss(scale: float) -> float:
        ep = replay(world, _throw_path(variant, world.config, duration, scale), duration)
        traj = ep.trajectory
        k = int(ep.result.match_time / world.config.control_period) if ep.result.heights_matched else -1
        return float(traj.ball_position[k, 0] - variant.target()[0])

    s0, s1 = 1.0, 1.02
    m0, m1 = signed_miss(s0), signed_miss(s1)
    for _ in range(iterations):
        if abs(m1) < 0.005 or m1 == m0:
            break
        s0, s1, m0 = s1, s1 - m1 * (s1 - s0) / (m1 - m0), m1
        m1 = signed_miss(s1)
    return _throw_path(variant, world.config, duration, s1)


def _via_demo(variant: TaskVariant, config: PhysicsConfig, duration: float, via: np.ndarray) -> Demonstration:
    t = _times(config, duration)
    p, v, a = _hermite_path(t, via.reshape(VIA_POINT_COUNT, 2), VIA_POINT_SPACING)
    return Demonstration(variant, t, p, v, a)


def _shaped_cost(ep: Episode, variant: TaskVariant) -> float:
    """The family's cost plus, when the ball never came down at rim height, how far below the rim it stayed."""
    r = ep.result
    if r.heights_matched:
        return r.cost
    traj = ep.trajectory
    cup_z = variant.spec.cup_floor(variant.named(), traj.ee_position)[:, 1]
    gap = float(np.max(traj.ball_position[:, 1] - (cup_z + variant.spec.cup.depth + BALL_RADIUS)))
    return r.cost + 100.0 * max(-gap, 0.0) + 10.0


def optimised_demonstration(
    variant: TaskVariant,
    world: ArmWorld,
    start: np.ndarray | None = None,
    budget: int = 1500,
    seed: int = 0,
    sigma0: float = 0.15,
    search_duration: float = 2.5,
    duration: float = EPISODE_DURATION,
) -> Demonstration:
    """Via-point path found by pycma. A candidate path is judged by the rollout of its *imitation*
    (the closed-loop fit of :class:`Imitation`, a fixed linear map of the path), so the search finds
    paths that the policy class can reproduce; the shaped cost (see :func:`_shaped_cost`) guides it
    while the ball never reaches the rim. Stops early once an imitation succeeds."""
    x0 = np.asarray(variant.spec.swing_start if start is None else start, dtype=float).reshape(-1)
    limits = world.config.limits
    lows = np.tile([limits.workspace_x[0], limits.workspace_z[0]], VIA_POINT_COUNT)
    highs = np.tile([limits.workspace_x[1], limits.workspace_z[1]], VIA_POINT_COUNT)
    imitate = Imitation(world.config, _times(world.config, duration))

    def evaluate(x: np.ndarray) -> tuple[float, bool]:
        # The fit sees the whole episode's path; the rollout is cut at search_duration, which the
        # first descent to rim height (t_m) of a useful candidate precedes.
        demo = _via_demo(variant, world.config, duration, np.asarray(x))
        policy = RbfPdPolicy(imitate(demo), world.config.control_period)
        ep = run_episode(world, variant, policy, search_duration)
        return _shaped_cost(ep, variant), ep.result.success

    best_x, (best_f, solved) = x0, evaluate(x0)
    es = cma.CMAEvolutionStrategy(
        x0, sigma0, {"seed": seed + 1, "bounds": [lows.tolist(), highs.tolist()], "maxfevals": budget, "verbose": -9}
    )
    while not solved and not es.stop():
        xs = es.ask()
        outcomes = [evaluate(x) for x in xs]
        es.tell(xs, [f for f, _ in outcomes])
        for x, (f, ok) in zip(xs, outcomes):
            if (ok and not solved) or (ok == solved and f < best_f):
                best_x, best_f, solved = np.asarray(x), f, ok
    return _via_demo(variant, world.config, duration, best_x)


def _minimum_jerk(variant: TaskVariant, world: ArmWorld, seed: int, start, **options) -> Demonstration:
    return reach_demonstration(variant, world.config)


def _ballistic(variant: TaskVariant, world: ArmWorld, seed: int, start, **options) -> Demonstration:
    return throw_demonstration(variant, world)


def _via_points(variant: TaskVariant, world: ArmWorld, seed: int, start, **options) -> Demonstration:
    return optimised_demonstration(variant, world, start, seed=seed, **options)


# The procedures a family names in its ``demonstration`` (tbtl_sim.core.families).
PROCEDURES = {"minimum_jerk": _minimum_jerk, "ballistic": _ballistic, "via_points": _via_points}


def demonstrate(variant: TaskVariant, world: ArmWorld, seed: int = 0, start: np.ndarray | None = None,
                **options) -> Demonstration:
    """The demonstration of ``variant`` by the procedure its family names (see the module docstring);
    ``seed`` (and ``start``, ``options``) steer the optimised procedure and are ignored by the analytic ones."""
    try:
        procedure = PROCEDURES[variant.spec.demonstration]
    except KeyError:
        raise ValueError(f"family {variant.family} names the demonstration {variant.spec.demonstration!r}; "
                         f"known: {', '.join(PROCEDURES)}") from None
    return procedure(variant, world, seed, start, **options)


def imitation_policy(variant: TaskVariant, world: ArmWorld, seed: int = 0) -> np.ndarray:
    """W (28 x 2) imitating ``variant``'s demonstration: :func:`demonstrate`, then :func:`fit_theta`."""
    return fit_theta(demonstrate(variant, world, seed), world.config)


# ----------------------------------------------------------------------------------- imitation
def closed_loop_response(
    config: PhysicsConfig, times: np.ndarray, gains: tuple[float, float], basis: RbfBasis = DEFAULT_BASIS
) -> tuple[np.ndarray, np.ndarray]:
    """(S+1, N) matrices (M_x, M_v): the tick-by-tick position and velocity of the PD-driven ideal-IK
    end-effector (no limits) when Theta is the n-th unit vector. The closed loop is linear in Theta,
    so x = M_x Theta and xdot = M_v Theta."""
    kp, kd = gains
    dt, h, n_sub = config.control_period, config.physics_period, config.substeps
    ticks = len(times) - 1
    phi = basis(times[:-1])
    phi_velocity = (basis(times[:-1] + dt) - basis(times[:-1] - dt)) / (2 * dt)
    position = np.zeros((ticks + 1, basis.count))
    velocity = np.zeros((ticks + 1, basis.count))
    x = np.zeros(basis.count)
    v = np.zeros(basis.count)
    for k in range(ticks):
        a = kp * (phi[k] - x) + kd * (phi_velocity[k] - v)
        for _ in range(n_sub):
            v = v + a * h
            x = x + v * h
        position[k + 1] = x
        velocity[k + 1] = v
    return position, velocity


def emphasis(demo: Demonstration) -> np.ndarray:
    """Per-tick weight of the demonstration in the fit: 1, and ``RELEASE_EMPHASIS`` on the last
    ``RELEASE_WINDOW`` s before a throw's release (the state there decides the throw)."""
    w = np.ones(len(demo.times))
    release = demo.variant.spec.release_time
    if release is not None:
        w[(demo.times > release - RELEASE_WINDOW) & (demo.times <= release + 1e-9)] = RELEASE_EMPHASIS
    return w


class Imitation:
    """The closed-loop least-squares fit as a fixed linear map from a path to W (D x A).

    Minimises ``sum_k e_k (|x_k - x_demo,k|^2 + velocity_weight^2 |xdot_k - xdot_demo,k|^2)`` over
    Theta (+ ridge ``ridge * ||M||_2^2 |Theta|^2``), where x_k, xdot_k are the closed-loop states of
    the PD law with ``gains`` (:func:`closed_loop_response`) and e_k the per-tick emphasis of
    :func:`emphasis`."""

    def __init__(
        self,
        config: PhysicsConfig,
        times: np.ndarray,
        gains: tuple[float, float] = IMITATION_GAINS,
        ridge: float = 1e-6,
        velocity_weight: float = 0.3,
        basis: RbfBasis = DEFAULT_BASIS,
    ) -> None:
        self.times = np.asarray(times)
        self.gains = gains
        self.velocity_weight = velocity_weight
        self.ridge = ridge
        self._M_x, self._M_v = closed_loop_response(config, self.times, gains, basis)
        self._plain = self._operator(np.ones(len(self.times)))

    def _operator(self, emphasis_weights: np.ndarray) -> np.ndarray:
        """(N, 2(S+1)) matrix mapping the stacked [positions; velocities] of a path to Theta."""
        e = np.sqrt(emphasis_weights)[:, None]
        M = np.vstack([e * self._M_x, self.velocity_weight * e * self._M_v])
        scale = float(np.linalg.norm(M, 2)) ** 2
        A = M.T @ M + self.ridge * scale * np.eye(M.shape[1])
        row_weights = np.concatenate([e[:, 0], self.velocity_weight * e[:, 0]])
        return np.linalg.solve(A, M.T) * row_weights

    def __call__(self, demo: Demonstration) -> np.ndarray:
        if len(demo.times) != len(self.times):
            raise ValueError(f"demonstration has {len(demo.times)} ticks, the fit was built for {len(self.times)}")
        weights = emphasis(demo)
        operator = self._plain if np.all(weights == 1.0) else self._operator(weights)
        theta = operator @ np.vstack([demo.position, demo.velocity])
        return _with_gains(theta, self.gains)


def fit_theta(demo: Demonstration, config: PhysicsConfig, **options) -> np.ndarray:
    """Imitation of one demonstration (see :class:`Imitation` for the fit and its options)."""
    return Imitation(config, demo.times, **options)(demo)


def fit_theta_open_loop(
    demo: Demonstration, gains: tuple[float, float] = IMITATION_GAINS, ridge: float = 1e-6,
    basis: RbfBasis = DEFAULT_BASIS,
) -> np.ndarray:
    """Plain imitation: W whose desired path Theta Phi(t) best fits the demonstrated positions."""
    phi = basis(demo.times)
    scale = float(np.linalg.norm(phi, 2)) ** 2
    theta = np.linalg.solve(phi.T @ phi + ridge * scale * np.eye(basis.count), phi.T @ demo.position)
    return _with_gains(theta, gains)


def _with_gains(theta: np.ndarray, gains: tuple[float, float]) -> np.ndarray:
    return np.vstack([theta, np.full((1, 2), gains[0]), np.full((1, 2), gains[1])])
