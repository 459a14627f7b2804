"""The four skill families (paper Sec. 4.1): parameters, scenes, costs and success. Pure numpy.

The cost's time step is ``COST_STEP`` = 0.1 s, whatever the control rate: the paper's t counts
cost steps, so with ticks k at times t_k = k dt the discount is ``gamma^(t_k / COST_STEP)`` and
every sum over time steps is the sum over ticks weighted by ``dt / COST_STEP`` (the Riemann sum of
the 10 Hz cost). The cost then does not change with the control rate, and gamma = 0.99 stays a
mild discount (0.95 over 0.5 s); counted per 120 Hz tick instead, it would make a throw that
lands early and 0.5 m off cheaper than a later one that hits (measured), so accuracy could never
win. With alpha = 0.001:

* reach (gamma = ``GAMMA`` = 0.99): ``J = sum_k w [gamma^(t_k/tau) (|x_k - x_target|^2 - b) + alpha |a_k|]``,
  w = dt / tau;
* throw, bic, cast (gamma = ``CATCH_GAMMA`` = 0.999):
  ``J = gamma^(t_m/tau) min(b1 (x_b - x_c)^2 - b, 0) + sum_k w alpha |a_k|``,
  where t_m is the first time the *descending* ball reaches the height of the cup/basket rim
  (linearly interpolated between ticks); when that never happens, ``J = sum_k w alpha |a_k|``.

``|a_k|`` is the Euclidean norm of the acceleration the end-effector executed (after clamping).
The reward radius of a family is ``sqrt(b / b1)``: misses beyond it earn nothing.

Why the catch families discount less: with gamma = 0.99, landing 0.1 s earlier earns 1% of b
(10), as much as a miss of 0.1 m costs with b1 = 1000, so learners traded accuracy for early
landings: the final costs of hits and near misses were the same (-880 .. -900). Measured
(4 targets, 1500 rollouts, seed 0), gamma 0.99 -> 0.999: cast -> cast tensor 75% -> 100%;
Scratch on cast 75% and throw -> cast 25% either way, throw -> throw 100% either way. Reach
keeps 0.99: its success (touching the target) does not depend on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tbtl_sim.physics import BALL_RADIUS, HOME_HEIGHT, CupGeometry, SceneSpec

GAMMA = 0.99  # discount per cost step (reach)
CATCH_GAMMA = 0.999  # discount per cost step of the catch time t_m (throw, bic, cast; see above)
ALPHA = 0.001  # weight of the action cost, per (m/s^2) and cost step
COST_STEP = 0.1  # s, tau: the time step of the cost (see the module docstring)
EPISODE_DURATION = 5.0  # s, T: the RBF centres span [0, 5] s

FAMILIES = ("reach", "throw", "bic", "cast")


@dataclass(frozen=True)
class FamilySpec:
    """Constants of one skill family."""

    name: str
    description: str
    parameter_names: tuple[str, ...]
    parameter_ranges: tuple[tuple[float, float], ...]  # SI units, inclusive
    b: float  # baseline of the cost
    b1: float | None = None  # weight of the squared miss (throw, bic, cast)
    success_radius: float = 0.0  # m: success if the miss is below this
    cup: CupGeometry | None = None  # the cup/basket (bic: on the end-effector)
    cup_position: tuple[float, float] | None = None  # m, fixed cup/basket floor centre (cast)
    release_time: float | None = None  # s, throw

    @property
    def reward_radius(self) -> float:
        """m, miss beyond which the catch term is zero: sqrt(b / b1)."""
        return float(np.sqrt(self.b / self.b1)) if self.b1 else float("nan")


BIC_CUP = CupGeometry(inner_radius=0.05, depth=0.08)
BASKET = CupGeometry(inner_radius=0.10, depth=0.10)
CAST_CUP = CupGeometry(inner_radius=0.06, depth=0.10)
# m: floor centre 0.25 m above the ground (held there; no stand is modelled), 0.9 m in front of home. On the ground, a string
# shorter than about 0.41 m could not bring the ball down to its rim from the workspace edge
# (x <= 0.7 m, z >= -0.5 m): half of the casting variants had no solution.
CAST_CUP_POSITION = (0.9, -HOME_HEIGHT + 0.25)

# Throw's b1 trades the reward radius sqrt(b / b1) against precision (measured, throw -> throw and
# reach -> throw, 4 targets, 1500 rollouts, seed 0). With b1 = 250 (radius 2 m) a hit and a 0.15 m
# miss differ by 5 in cost, less than landing 0.1 s earlier earns through the discount (10), so
# the learners stopped at near misses (75% success from throw sources); with b1 = 2500 (0.63 m)
# transfer from throwing hit 4/4 but Scratch and reach sources got no signal (0/4, 1-2/4); b1 = 1000
# (1 m): 4/4 from throwing, 2-3/4 from reaching, Scratch 1/4.
FAMILY_SPECS: dict[str, FamilySpec] = {
    "reach": FamilySpec(
        name="reach",
        description="move the end-effector to a target and stay there",
        parameter_names=("target_x", "target_z"),
        parameter_ranges=((-0.5, 0.5), (-0.4, 0.4)),
        b=0.0025,  # (5 cm)^2: a tick closer than 5 cm earns a negative cost
        # Success: the end-effector comes within 2 cm of the target. Not "and stays there": the
        # discounted cost hardly weighs late ticks (gamma^600 = 0.002), so holding is not what it asks.
        success_radius=0.02,
    ),
    "throw": FamilySpec(
        name="throw",
        description="throw the held ball (released at a fixed time) into a basket",
        parameter_names=("basket_x", "basket_z"),
        parameter_ranges=((1.0, 2.0), (-1.0, -0.6)),  # basket floor centre; floor -1.0 = on the ground
        b=1000.0,
        b1=1000.0,  # reward radius 1 m (see the note above FAMILY_SPECS)
        success_radius=BASKET.inner_radius - BALL_RADIUS,
        cup=BASKET,
        release_time=0.8,
    ),
    "bic": FamilySpec(
        name="bic",
        description="ball-in-cup: swing the ball on its string up and catch it in the cup held by the end-effector",
        parameter_names=("string_length", "ball_mass"),
        parameter_ranges=((0.25, 0.45), (0.03, 0.15)),
        b=1000.0,
        b1=1.0e4,  # reward radius 0.32 m
        success_radius=BIC_CUP.inner_radius - BALL_RADIUS,
        cup=BIC_CUP,
    ),
    "cast": FamilySpec(
        name="cast",
        description="casting: swing the ball on its string into a fixed cup on the ground",
        parameter_names=("string_length", "ball_mass"),
        parameter_ranges=((0.3, 0.5), (0.03, 0.15)),
        b=1000.0,
        b1=1000.0,  # reward radius 1 m
        success_radius=CAST_CUP.inner_radius - BALL_RADIUS,
        cup=CAST_CUP,
        cup_position=CAST_CUP_POSITION,
    ),
}


def family_spec(family: str) -> FamilySpec:
    """The spec of ``family``; ``ValueError`` for an unknown name."""
    try:
        return FAMILY_SPECS[family]
    except (KeyError, TypeError):
        raise ValueError(f"unknown skill family {family!r}; expected one of {', '.join(FAMILIES)}") from None


@dataclass(frozen=True)
class TaskVariant:
    """One task of a family: its parameter values (SI units), validated against the ranges."""

    family: str
    parameters: tuple[float, ...]

    def __post_init__(self) -> None:
        spec = family_spec(self.family)
        values = tuple(float(v) for v in self.parameters)
        object.__setattr__(self, "parameters", values)
        if len(values) != len(spec.parameter_names):
            raise ValueError(
                f"{self.family} takes {len(spec.parameter_names)} parameters {spec.parameter_names}, got {len(values)}"
            )
        for name, value, (low, high) in zip(spec.parameter_names, values, spec.parameter_ranges):
            if not np.isfinite(value) or not (low <= value <= high):
                raise ValueError(f"{self.family} parameter {name} = {value} is outside its range [{low}, {high}]")

    @classmethod
    def from_named(cls, family: str, names, values) -> TaskVariant:
        """Build from parameter names and values in any order (as in a TaskSpec message)."""
        spec = family_spec(family)
        names, values = list(names), list(values)
        if len(names) != len(values):
            raise ValueError(f"{len(names)} parameter names but {len(values)} values")
        given = dict(zip(names, values))
        if len(given) != len(names):
            raise ValueError(f"duplicate parameter names in {names}")
        unknown = sorted(set(given) - set(spec.parameter_names))
        missing = [n for n in spec.parameter_names if n not in given]
        if unknown or missing:
            raise ValueError(
                f"{family} takes parameters {list(spec.parameter_names)}; unknown {unknown}, missing {missing}"
            )
        return cls(family, tuple(given[n] for n in spec.parameter_names))

    @property
    def spec(self) -> FamilySpec:
        return family_spec(self.family)

    def named(self) -> dict[str, float]:
        return dict(zip(self.spec.parameter_names, self.parameters))

    def scene(self) -> SceneSpec:
        """The world this task is played in."""
        spec, values = self.spec, self.named()
        if self.family == "reach":
            return SceneSpec()
        if self.family == "throw":
            return SceneSpec(
                ball_mass=0.1, ball_held_until=spec.release_time, fixed_cup=spec.cup,
                fixed_cup_position=(values["basket_x"], values["basket_z"]),
            )
        if self.family == "bic":
            return SceneSpec(
                ball_mass=values["ball_mass"], string_length=values["string_length"], cup_on_effector=spec.cup
            )
        return SceneSpec(
            ball_mass=values["ball_mass"], string_length=values["string_length"], fixed_cup=spec.cup,
            fixed_cup_position=spec.cup_position,
        )

    def target(self) -> tuple[float, float]:
        """Reach: the goal position; otherwise the fixed cup/basket floor centre (bic: the cup moves)."""
        values = self.named()
        if self.family == "reach":
            return (values["target_x"], values["target_z"])
        if self.family == "throw":
            return (values["basket_x"], values["basket_z"])
        if self.family == "cast":
            return self.spec.cup_position
        return (0.0, 0.0)


def sample_variants(family: str, count: int, seed: int) -> list[TaskVariant]:
    """``count`` variants drawn uniformly from the family's ranges with ``numpy`` Generator ``seed``."""
    spec = family_spec(family)
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    rng = np.random.default_rng([int(seed), FAMILIES.index(family)])
    lows = np.array([r[0] for r in spec.parameter_ranges])
    highs = np.array([r[1] for r in spec.parameter_ranges])
    return [TaskVariant(family, tuple(rng.uniform(lows, highs))) for _ in range(count)]


SOURCE_COUNT, TARGET_COUNT = 16, 50
SOURCE_SEED, TARGET_SEED = 0, 1


def source_variants(family: str, count: int = SOURCE_COUNT) -> list[TaskVariant]:
    """The experiments' source tasks of a family (seed ``SOURCE_SEED``)."""
    return sample_variants(family, count, SOURCE_SEED)


def target_variants(family: str, count: int = TARGET_COUNT) -> list[TaskVariant]:
    """The experiments' target tasks of a family (seed ``TARGET_SEED``, disjoint draws from the sources)."""
    return sample_variants(family, count, TARGET_SEED)


@dataclass(frozen=True)
class CostBreakdown:
    """The value of a cost function on one trajectory (see the module docstring)."""

    cost: float
    action_cost: float
    task_cost: float
    success: bool
    heights_matched: bool
    match_time: float  # s, NaN if none
    miss_distance: float  # m, NaN if none


def action_cost(actions: np.ndarray, control_period: float) -> float:
    """``sum_k (dt / tau) alpha |a_k|`` over the executed accelerations (S x 2)."""
    return float(ALPHA * control_period / COST_STEP * np.sqrt((np.asarray(actions) ** 2).sum(axis=1)).sum())


def reach_cost(variant: TaskVariant, ee_positions: np.ndarray, actions: np.ndarray,
               control_period: float) -> CostBreakdown:
    """Reach cost: ee_positions has S+1 rows (ticks 0..S), actions S rows."""
    spec = variant.spec
    target = np.asarray(variant.target())
    ticks = len(actions)
    sq = ((ee_positions[:ticks] - target) ** 2).sum(axis=1)
    steps = np.arange(ticks) * (control_period / COST_STEP)
    task = float((control_period / COST_STEP) * (GAMMA**steps * (sq - spec.b)).sum())
    act = action_cost(actions, control_period)
    closest = float(np.sqrt(((ee_positions - target) ** 2).sum(axis=1).min()))
    return CostBreakdown(task + act, act, task, closest < spec.success_radius, False, float("nan"), closest)


def first_descending_crossing(relative_height: np.ndarray) -> float | None:
    """Fractional tick at which ``relative_height`` first goes from > 0 to <= 0, or None."""
    h = np.asarray(relative_height)
    above = h[:-1] > 0.0
    crossing = np.flatnonzero(above & (h[1:] <= 0.0))
    if crossing.size == 0:
        return None
    k = int(crossing[0])
    return k + h[k] / (h[k] - h[k + 1])


def catch_cost(
    variant: TaskVariant,
    ball_positions: np.ndarray,
    cup_positions: np.ndarray,
    actions: np.ndarray,
    control_period: float,
) -> CostBreakdown:
    """Throw/bic/cast cost from the ball's and the cup floor's positions at ticks 0..S."""
    spec = variant.spec
    act = action_cost(actions, control_period)
    rim = cup_positions[:, 1] + spec.cup.depth
    crossing = first_descending_crossing(ball_positions[:, 1] - rim)
    if crossing is None:
        return CostBreakdown(act, act, 0.0, False, False, float("nan"), float("nan"))
    k = int(crossing)
    frac = crossing - k
    dx = (ball_positions[:, 0] - cup_positions[:, 0])
    miss = abs(float(dx[k] + frac * (dx[min(k + 1, len(dx) - 1)] - dx[k])))
    match_time = crossing * control_period
    task = float(CATCH_GAMMA ** (match_time / COST_STEP) * min(spec.b1 * miss**2 - spec.b, 0.0))
    return CostBreakdown(task + act, act, task, miss < spec.success_radius, True, match_time, miss)
