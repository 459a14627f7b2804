"""The skill families, one class each, and their registry: the paper's four (Sec. 4.1) and a held-out fifth,
strike. Pure numpy.

dm_control suite style: a family owns its parameters and ranges, the scene a variant is played
in (:meth:`SkillFamily.scene`), its target, its cost and success (:meth:`SkillFamily.cost`), the
shape of its goal for markers and pictures (:meth:`SkillFamily.goal`) and the name of the
procedure that demonstrates it (``demonstration``, run by ``tbtl_learner.core.demonstrations``).
``FAMILY_REGISTRY`` lists them in a fixed order (the order seeds the variant sampling); a new
family is one class and one registry entry, and the contract tests cover it at once.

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

from tbtl_sim.core.physics import BALL_RADIUS, HOME_HEIGHT, CupGeometry, SceneSpec

GAMMA = 0.99  # discount per cost step (reach)
CATCH_GAMMA = 0.999  # discount per cost step of the catch time t_m (throw, bic, cast; see above)
ALPHA = 0.001  # weight of the action cost, per (m/s^2) and cost step
COST_STEP = 0.1  # s, tau: the time step of the cost (see the module docstring)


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
    in_cup_at_end: bool = False  # catch families: the ball's centre is inside the cup/basket at the last tick
    end_distance: float = float("nan")  # m, catch families: ball centre to the cup's inner centre at the last tick


@dataclass(frozen=True)
class GoalShape:
    """What a marker or a picture draws as a variant's goal: a target point with its success radius
    (``cup`` None) or a cup/basket (an open box) whose floor centre is ``position``."""

    position: tuple[float, float]  # m, tbtl_home: the target, or the cup's floor centre
    radius: float  # m: success radius of a target, inner half-width of a cup
    cup: CupGeometry | None
    label: str


def action_cost(actions: np.ndarray, control_period: float) -> float:
    """``sum_k (dt / tau) alpha |a_k|`` over the executed accelerations (S x 2)."""
    return float(ALPHA * control_period / COST_STEP * np.sqrt((np.asarray(actions) ** 2).sum(axis=1)).sum())


def first_descending_crossing(relative_height: np.ndarray) -> float | None:
    """Fractional tick at which ``relative_height`` first goes from > 0 to <= 0, or None."""
    h = np.asarray(relative_height)
    above = h[:-1] > 0.0
    crossing = np.flatnonzero(above & (h[1:] <= 0.0))
    if crossing.size == 0:
        return None
    k = int(crossing[0])
    return k + h[k] / (h[k] - h[k + 1])


@dataclass(frozen=True)
class SkillFamily:
    """Constants and hooks of one skill family; subclasses fill them in. Values are a variant's
    parameters by name (``TaskVariant.named()``), SI units."""

    name: str = ""
    description: str = ""
    parameter_names: tuple[str, ...] = ()
    parameter_ranges: tuple[tuple[float, float], ...] = ()  # SI units, inclusive
    b: float = 0.0  # baseline of the cost
    b1: float | None = None  # weight of the squared miss (catch families)
    success_radius: float = 0.0  # m: success if the miss is below this
    cup: CupGeometry | None = None  # the cup/basket (bic: on the end-effector)
    release_time: float | None = None  # s, a held ball is released then (throw)
    demonstration: str = ""  # procedure of tbtl_learner.core.demonstrations that demonstrates it
    swing_start: tuple[tuple[float, float], ...] = ()  # m: via points the optimised demonstration starts from

    @property
    def reward_radius(self) -> float:
        """m, miss beyond which the catch term is zero: sqrt(b / b1)."""
        return float(np.sqrt(self.b / self.b1)) if self.b1 else float("nan")

    @property
    def cup_on_effector(self) -> bool:
        """The cup rides on the end-effector (so it is drawn where it was at t_m)."""
        return False

    def scene(self, values: dict[str, float]) -> SceneSpec:
        """The world a variant is played in."""
        raise NotImplementedError

    def target(self, values: dict[str, float]) -> tuple[float, float]:
        """m, tbtl_home: the goal position (reach) or the fixed cup/basket floor centre; (0, 0) for a cup that moves."""
        raise NotImplementedError

    def cost(self, values: dict[str, float], ee_position: np.ndarray, ball_position: np.ndarray,
             actions: np.ndarray, control_period: float) -> CostBreakdown:
        """The family's cost and success on a trajectory: positions at ticks 0..S (S+1 rows), actions S rows."""
        raise NotImplementedError

    def goal(self, values: dict[str, float], ee_position: np.ndarray) -> GoalShape:
        """The goal to draw when the end-effector is at ``ee_position``."""
        raise NotImplementedError


@dataclass(frozen=True)
class Reach(SkillFamily):
    """Move the end-effector to a target. Success: it comes within 2 cm of the target. Not "and stays
    there": the discounted cost hardly weighs late ticks (gamma^600 = 0.002), so holding is not what it asks."""

    name: str = "reach"
    description: str = "move the end-effector to a target and stay there"
    parameter_names: tuple[str, ...] = ("target_x", "target_z")
    parameter_ranges: tuple[tuple[float, float], ...] = ((-0.5, 0.5), (-0.4, 0.4))
    b: float = 0.0025  # (5 cm)^2: a tick closer than 5 cm earns a negative cost
    success_radius: float = 0.02
    demonstration: str = "minimum_jerk"

    def scene(self, values: dict[str, float]) -> SceneSpec:
        return SceneSpec()

    def target(self, values: dict[str, float]) -> tuple[float, float]:
        return (values["target_x"], values["target_z"])

    def cost(self, values, ee_position, ball_position, actions, control_period) -> CostBreakdown:
        """``J = sum_k w [gamma^(t_k/tau) (d_k^2 - b) + alpha |a_k|]`` (module docstring)."""
        target = np.asarray(self.target(values))
        ticks = len(actions)
        sq = ((ee_position[:ticks] - target) ** 2).sum(axis=1)
        steps = np.arange(ticks) * (control_period / COST_STEP)
        task = float((control_period / COST_STEP) * (GAMMA**steps * (sq - self.b)).sum())
        act = action_cost(actions, control_period)
        closest = float(np.sqrt(((ee_position - target) ** 2).sum(axis=1).min()))
        return CostBreakdown(task + act, act, task, closest < self.success_radius, False, float("nan"), closest)

    def goal(self, values, ee_position) -> GoalShape:
        return GoalShape(self.target(values), self.success_radius, None, "target")


@dataclass(frozen=True)
class CatchFamily(SkillFamily):
    """A family scored by where the descending ball crosses the rim height of a cup (throw, bic, cast)."""

    def cup_floor(self, values: dict[str, float], ee_position: np.ndarray) -> np.ndarray:
        """(S+1, 2) m: the cup's floor centre at every tick (a fixed cup: its position throughout)."""
        return np.broadcast_to(np.asarray(self.target(values), dtype=float), np.shape(ee_position))

    def rim_height(self, values: dict[str, float], ee_z: float) -> float:
        """m: the rim's height at one tick with the end-effector at height ``ee_z``, in Python floats (what
        ``cup_floor(...)[:, 1] + cup.depth`` gives that tick, to the bit)."""
        return float(self.target(values)[1]) + self.cup.depth

    def cost(self, values, ee_position, ball_position, actions, control_period) -> CostBreakdown:
        """``J = gamma^(t_m/tau) min(b1 (x_b - x_c)^2 - b, 0) + sum_k w alpha |a_k|`` (module docstring)."""
        cup_positions = self.cup_floor(values, ee_position)
        act = action_cost(actions, control_period)
        rim = cup_positions[:, 1] + self.cup.depth
        inside = self.inside_cup(ball_position[-1], cup_positions[-1])
        centre = cup_positions[-1] + (0.0, self.cup.depth / 2)
        end_distance = float(np.hypot(*(ball_position[-1] - centre)))
        crossing = first_descending_crossing(ball_position[:, 1] - rim)
        if crossing is None:
            return CostBreakdown(act, act, 0.0, False, False, float("nan"), float("nan"), inside, end_distance)
        k = int(crossing)
        frac = crossing - k
        dx = ball_position[:, 0] - cup_positions[:, 0]
        miss = abs(float(dx[k] + frac * (dx[min(k + 1, len(dx) - 1)] - dx[k])))
        match_time = crossing * control_period
        task = float(CATCH_GAMMA ** (match_time / COST_STEP) * min(self.b1 * miss**2 - self.b, 0.0))
        return CostBreakdown(task + act, act, task, miss < self.success_radius, True, match_time, miss, inside,
                             end_distance)

    def inside_cup(self, ball: np.ndarray, floor: np.ndarray) -> bool:
        """The ball's centre lies in the cup's open box (within its inner half-width of the floor centre,
        between its floor and its rim): "a catch that means it", checked at the episode's last tick."""
        dx, dz = float(ball[0] - floor[0]), float(ball[1] - floor[1])
        return bool(abs(dx) <= self.cup.inner_radius and 0.0 <= dz <= self.cup.depth)

    def goal(self, values, ee_position) -> GoalShape:
        floor = ee_position if self.cup_on_effector else self.target(values)
        return GoalShape((float(floor[0]), float(floor[1])), self.cup.inner_radius, self.cup, self._cup_label)

    _cup_label = "cup"


BIC_CUP = CupGeometry(inner_radius=0.05, depth=0.08)
BASKET = CupGeometry(inner_radius=0.10, depth=0.10)
CAST_CUP = CupGeometry(inner_radius=0.06, depth=0.10)
# m: floor centre 0.25 m above the ground (held there; no stand is modelled), 0.9 m in front of home. On the
# ground, a string shorter than about 0.41 m could not bring the ball down to its rim from the workspace edge
# (x <= 0.7 m, z >= -0.5 m): half of the casting variants had no solution.
CAST_CUP_POSITION = (0.9, -HOME_HEIGHT + 0.25)
THROWN_BALL_MASS = 0.1  # kg


@dataclass(frozen=True)
class Throw(CatchFamily):
    """Throw the held ball, released at a fixed time, into a basket.

    b1 trades the reward radius sqrt(b / b1) against precision (measured, throw -> throw and
    reach -> throw, 4 targets, 1500 rollouts, seed 0). With b1 = 250 (radius 2 m) a hit and a 0.15 m
    miss differ by 5 in cost, less than landing 0.1 s earlier earns through the discount (10), so
    the learners stopped at near misses (75% success from throw sources); with b1 = 2500 (0.63 m)
    transfer from throwing hit 4/4 but Scratch and reach sources got no signal (0/4, 1-2/4); b1 = 1000
    (1 m): 4/4 from throwing, 2-3/4 from reaching, Scratch 1/4."""

    name: str = "throw"
    description: str = "throw the held ball (released at a fixed time) into a basket"
    parameter_names: tuple[str, ...] = ("basket_x", "basket_z")
    parameter_ranges: tuple[tuple[float, float], ...] = ((1.0, 2.0), (-1.0, -0.6))  # floor centre; -1.0 = ground
    b: float = 1000.0
    b1: float | None = 1000.0  # reward radius 1 m
    success_radius: float = BASKET.inner_radius - BALL_RADIUS
    cup: CupGeometry | None = BASKET
    release_time: float | None = 0.8
    demonstration: str = "ballistic"
    _cup_label = "basket"

    def scene(self, values: dict[str, float]) -> SceneSpec:
        return SceneSpec(ball_mass=THROWN_BALL_MASS, ball_held_until=self.release_time, fixed_cup=self.cup,
                         fixed_cup_position=self.target(values))

    def target(self, values: dict[str, float]) -> tuple[float, float]:
        return (values["basket_x"], values["basket_z"])


@dataclass(frozen=True)
class BallInCup(CatchFamily):
    """Swing the ball on its string up and catch it in the cup held by the end-effector."""

    name: str = "bic"
    description: str = ("ball-in-cup: swing the ball on its string up and catch it in the cup held by the "
                        "end-effector")
    parameter_names: tuple[str, ...] = ("string_length", "ball_mass")
    parameter_ranges: tuple[tuple[float, float], ...] = ((0.25, 0.45), (0.03, 0.15))
    b: float = 1000.0
    b1: float | None = 1.0e4  # reward radius 0.32 m
    success_radius: float = BIC_CUP.inner_radius - BALL_RADIUS
    cup: CupGeometry | None = BIC_CUP
    demonstration: str = "via_points"
    # A sideways swing, then a jerk up and back over the ball's landing point.
    swing_start: tuple[tuple[float, float], ...] = (
        (0.05, 0.0), (0.12, -0.02), (0.05, -0.05), (-0.08, 0.1), (-0.12, 0.3), (-0.1, 0.25), (-0.06, 0.1), (-0.05, 0.05))

    @property
    def cup_on_effector(self) -> bool:
        return True

    def scene(self, values: dict[str, float]) -> SceneSpec:
        return SceneSpec(ball_mass=values["ball_mass"], string_length=values["string_length"], cup_on_effector=self.cup)

    def target(self, values: dict[str, float]) -> tuple[float, float]:
        return (0.0, 0.0)

    def cup_floor(self, values: dict[str, float], ee_position: np.ndarray) -> np.ndarray:
        return ee_position

    def rim_height(self, values: dict[str, float], ee_z: float) -> float:
        return ee_z + self.cup.depth


@dataclass(frozen=True)
class Casting(CatchFamily):
    """Swing the ball on its string into a fixed cup in front of the arm."""

    name: str = "cast"
    description: str = "casting: swing the ball on its string into a fixed cup on the ground"
    parameter_names: tuple[str, ...] = ("string_length", "ball_mass")
    parameter_ranges: tuple[tuple[float, float], ...] = ((0.3, 0.5), (0.03, 0.15))
    b: float = 1000.0
    b1: float | None = 1000.0  # reward radius 1 m
    success_radius: float = CAST_CUP.inner_radius - BALL_RADIUS
    cup: CupGeometry | None = CAST_CUP
    demonstration: str = "via_points"
    # Swing back, then forward and down towards the cup.
    swing_start: tuple[tuple[float, float], ...] = (
        (-0.1, 0.05), (-0.2, 0.1), (-0.1, 0.1), (0.2, 0.05), (0.45, -0.05), (0.55, -0.2), (0.55, -0.35), (0.55, -0.4))

    def scene(self, values: dict[str, float]) -> SceneSpec:
        return SceneSpec(ball_mass=values["ball_mass"], string_length=values["string_length"], fixed_cup=self.cup,
                         fixed_cup_position=CAST_CUP_POSITION)

    def target(self, values: dict[str, float]) -> tuple[float, float]:
        return CAST_CUP_POSITION


def closest_approach(path: np.ndarray, point: np.ndarray) -> tuple[float, float]:
    """(fractional tick, distance) of the path's closest approach to ``point``, the path (S+1 x 2) taken as straight
    between ticks: the first of the nearest points if several are as near."""
    path, point = np.asarray(path, dtype=float), np.asarray(point, dtype=float)
    start, step = path[:-1], np.diff(path, axis=0)
    length_sq = (step**2).sum(axis=1)
    along = np.divide(((point - start) * step).sum(axis=1), length_sq, out=np.zeros(len(step)), where=length_sq > 0)
    along = np.clip(along, 0.0, 1.0)
    distance = np.hypot(*(start + along[:, None] * step - point).T)
    k = int(np.argmin(distance))
    return k + float(along[k]), float(distance[k])


STRIKE_STRING_LENGTH = 0.4  # m
STRIKE_BALL_MASS = 0.08  # kg
STRIKE_TARGET_RADIUS = 0.03  # m: the hanging target, drawn as a disc (the ball passes through it: no contact)


@dataclass(frozen=True)
class Strike(SkillFamily):
    """Strike a target hanging in front of the arm with the ball on its string (held out: designed after ours was
    frozen, and used to tune nothing). The targets lie beyond the end-effector's workspace (x <= 0.7 m) by more
    than the string hangs from it at rest, so the ball must be swung out to them.

    ``J = gamma^(t_m/tau) min(b1 d^2 - b, 0) + sum_k w alpha |a_k|``, the catch families' form (gamma =
    CATCH_GAMMA), with d the ball centre's closest approach to the target's centre over the episode (the path
    straight between ticks) and t_m its time. Success: d below the target's radius plus the ball's."""

    name: str = "strike"
    description: str = "strike a hanging target with the ball on its string"
    parameter_names: tuple[str, ...] = ("target_x", "target_z")
    parameter_ranges: tuple[tuple[float, float], ...] = ((0.8, 1.0), (-0.3, 0.1))
    b: float = 1000.0
    b1: float | None = 1000.0  # reward radius 1 m (as throw's, cast's): the ball at rest is 0.81-1.12 m away
    success_radius: float = STRIKE_TARGET_RADIUS + BALL_RADIUS
    demonstration: str = "via_points"
    # Swing back, then forward to the workspace's edge and hold there: the ball swings on out and up.
    swing_start: tuple[tuple[float, float], ...] = (
        (-0.1, 0.0), (-0.25, 0.05), (-0.1, 0.1), (0.25, 0.1), (0.55, 0.05), (0.7, 0.0), (0.7, 0.0), (0.7, 0.0))

    def scene(self, values: dict[str, float]) -> SceneSpec:
        return SceneSpec(ball_mass=STRIKE_BALL_MASS, string_length=STRIKE_STRING_LENGTH)

    def target(self, values: dict[str, float]) -> tuple[float, float]:
        return (values["target_x"], values["target_z"])

    def cost(self, values, ee_position, ball_position, actions, control_period) -> CostBreakdown:
        """``J = gamma^(t_m/tau) min(b1 d^2 - b, 0) + sum_k w alpha |a_k|`` (class docstring)."""
        act = action_cost(actions, control_period)
        tick, miss = closest_approach(ball_position, np.asarray(self.target(values)))
        match_time = tick * control_period
        task = float(CATCH_GAMMA ** (match_time / COST_STEP) * min(self.b1 * miss**2 - self.b, 0.0))
        return CostBreakdown(task + act, act, task, miss < self.success_radius, True, match_time, miss)

    def goal(self, values, ee_position) -> GoalShape:
        return GoalShape(self.target(values), STRIKE_TARGET_RADIUS, None, "target")


FAMILY_REGISTRY: dict[str, SkillFamily] = {f.name: f for f in (Reach(), Throw(), BallInCup(), Casting(), Strike())}
ALL_FAMILIES = tuple(FAMILY_REGISTRY)  # this order seeds the sampling (tbtl_sim.core.tasks.sample_variants)
FAMILIES = ALL_FAMILIES[:4]  # ("reach", "throw", "bic", "cast"): the study's families, the ones ours was tuned on
HELD_OUT_FAMILIES = ALL_FAMILIES[4:]  # ("strike",): evaluated only, by an evaluation fixed before it ran


def family(name: str) -> SkillFamily:
    """The family called ``name``; ``ValueError`` for an unknown name."""
    try:
        return FAMILY_REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown skill family {name!r}; expected one of {', '.join(ALL_FAMILIES)}") from None
