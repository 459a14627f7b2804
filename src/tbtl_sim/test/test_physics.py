"""The pybullet world: free flight, the string as a pendulum, the cup, the arm's limits."""

import math

import numpy as np
import pytest

from tbtl_sim.core.physics import BALL_RADIUS, GRAVITY, HOME_HEIGHT, ArmLimits, ArmWorld, PhysicsConfig
from tbtl_sim.core.tasks import TaskVariant, source_variants


@pytest.fixture(scope="module")
def world():
    with ArmWorld() as w:
        yield w


def test_slack_string_means_free_fall(world):
    # bic scene, ball placed 0.1 m below the end-effector: the 0.35 m string is slack.
    world.reset(TaskVariant("bic", (0.35, 0.1)).scene())
    world.place_ball((0.0, -0.1), (0.5, 1.0))
    velocities = []
    for _ in range(24):  # 0.2 s: the ball rises and falls but stays within 0.35 m of the end-effector
        world.step(np.zeros(2))
        velocities.append(world.ball_velocity.copy())
        assert world.string_stretch < 0.0
    v = np.array(velocities)
    accel = np.diff(v, axis=0) / world.config.control_period
    assert accel[:, 1] == pytest.approx(-GRAVITY, abs=1e-9)
    assert accel[:, 0] == pytest.approx(0.0, abs=1e-9)


def test_taut_string_swings_with_the_pendulum_period(world):
    length, mass = 0.4, 0.1
    k = world.config.string.stiffness
    world.reset(TaskVariant("bic", (length, mass)).scene())
    effective = length + mass * GRAVITY / k  # hanging stretch of the elastic string
    angle = 0.05  # rad, small amplitude
    world.place_ball((effective * math.sin(angle), -effective * math.cos(angle)))
    xs = []
    for _ in range(int(6.0 * world.config.control_rate)):
        world.step(np.zeros(2))
        xs.append(world.ball_position[0])
    xs = np.array(xs)
    t = np.arange(1, len(xs) + 1) * world.config.control_period
    crossings = [t[i] + (t[i + 1] - t[i]) * xs[i] / (xs[i] - xs[i + 1])
                 for i in range(len(xs) - 1) if xs[i] > 0 >= xs[i + 1]]
    period = float(np.mean(np.diff(crossings)))
    theory = 2 * math.pi * math.sqrt(effective / GRAVITY)
    assert period == pytest.approx(theory, rel=0.01)


def test_ball_dropped_into_the_cup_stays_in(world):
    variant = TaskVariant("bic", (0.3, 0.05))
    world.reset(variant.scene())
    cup = variant.spec.cup
    world.place_ball((0.01, cup.depth + 0.1), (0.0, 0.0))  # above the opening, string slack
    for _ in range(int(2.0 * world.config.control_rate)):
        world.step(np.zeros(2))
    x, z = world.ball_position
    assert abs(x) < cup.inner_radius
    assert 0.0 < z < cup.depth  # resting on the floor inside the walls
    assert z == pytest.approx(BALL_RADIUS, abs=0.005)


def test_limits_are_respected():
    limits = ArmLimits(max_acceleration=10.0, max_speed=1.0, workspace_x=(-0.3, 0.3), workspace_z=(-0.2, 0.2))
    with ArmWorld(PhysicsConfig(limits=limits)) as world:
        world.reset(TaskVariant("reach", (0.0, 0.0)).scene())
        applied = world.step(np.array([1e6, -1e6]))
        assert applied.tolist() == [10.0, -10.0]
        assert world.step(np.array([np.nan, 1.0])).tolist() == [0.0, 0.0]
        for _ in range(240):
            world.step(np.array([10.0, -10.0]))
            assert np.all(np.abs(world.ee_velocity) <= 1.0)
            assert -0.3 <= world.ee_position[0] <= 0.3 and -0.2 <= world.ee_position[1] <= 0.2
        assert world.ee_position.tolist() == [0.3, -0.2]


def test_track_equals_stepping_the_pd_law_tick_by_tick_and_stops_before_a_command_that_is_not_finite():
    """ArmWorld.track (the PD law's float loop) gives what step() gives under Eq. (4)'s law computed in numpy, to the
    bit, through the acceleration, speed and workspace clamps; it stops before a tick whose command is not finite."""
    limits = ArmLimits(max_acceleration=10.0, max_speed=1.0, workspace_x=(-0.3, 0.3), workspace_z=(-0.2, 0.2))
    rng = np.random.default_rng(3)
    ticks = 240
    t = np.arange(ticks) / 120.0
    x_d = np.stack([0.5 * np.sin(3.0 * t), 0.4 * np.cos(5.0 * t) - 0.4], axis=1) + rng.normal(0, 0.01, (ticks, 2))
    v_d = rng.normal(0.0, 2.0, (ticks, 2))
    kp, kd = np.array([300.0, 40.0]), np.array([20.0, 3.0])
    x_d[200, 1] = np.nan
    with ArmWorld(PhysicsConfig(limits=limits)) as reference, ArmWorld(PhysicsConfig(limits=limits)) as fast:
        for w in (reference, fast):
            w.reset(TaskVariant("reach", (0.0, 0.0)).scene())
        expected = []
        for k in range(200):
            command = kp * (x_d[k] - reference.ee_position) + kd * (v_d[k] - reference.ee_velocity)
            applied = reference.step(command)
            expected.append((command.tolist(), applied.tolist(), reference.ee_position.tolist(),
                             reference.ee_velocity.tolist()))
        ticks = fast.track(kp, kd, x_d, v_d)
        commands, applied, positions, velocities = ticks.commands, ticks.applied, ticks.positions, ticks.velocities
        assert ticks.balls is None and ticks.stretches is None and not ticks.until_met
        assert len(commands) == 200  # stopped before tick 200, whose x_d is NaN
        assert [[r.tolist() for r in row] for row in zip(commands, applied, positions, velocities)] == [
            list(row) for row in expected]
        assert any(abs(a[0]) == 10.0 for _, a, _, _ in expected)  # the clamps were exercised
        assert any(abs(v[0]) == 1.0 for _, _, _, v in expected) and any(abs(p[1]) == 0.2 for _, _, p, _ in expected)
        assert fast.tick == reference.tick == 200 and fast.time == reference.time
        assert fast.ee_position.tolist() == reference.ee_position.tolist()


def test_track_with_the_ball_equals_stepping_and_ends_after_the_tick_until_names():
    """While the ball flies, ArmWorld.track runs its substeps as step() does: the same end-effector, ball and string
    stretch after every tick, to the bit; ``until(ee_z, ball_z)`` is asked after each tick and ends the call after
    the first tick it is true for; once the ball is stopped the ticks move the end-effector alone."""
    rng = np.random.default_rng(5)
    ticks = 120
    x_d, v_d = rng.normal(0.0, 0.2, (ticks, 2)), rng.normal(0.0, 1.0, (ticks, 2))
    kp, kd = np.array([200.0, 200.0]), np.array([25.0, 25.0])
    for variant in (source_variants(family, 1)[0] for family in ("throw", "bic", "cast")):
        with ArmWorld() as reference, ArmWorld() as fast:
            for w in (reference, fast):
                w.reset(variant.scene())
            expected = []
            for k in range(ticks):
                reference.step(kp * (x_d[k] - reference.ee_position) + kd * (v_d[k] - reference.ee_velocity))
                expected.append((*reference.ee_position.tolist(), *reference.ball_position.tolist(),
                                 *reference.ball_velocity.tolist(), reference.string_stretch))
            asked = []

            def until(ee_z, ball_z, asked=asked):
                asked.append((ee_z, ball_z))
                return len(asked) == 70

            first = fast.track(kp, kd, x_d, v_d, until)
            assert first.until_met and len(first.commands) == 70 and asked[-1] == (first.positions[-1][1], first.balls[-1][1])
            rest = fast.track(kp, kd, x_d[70:], v_d[70:])
            assert len(rest.commands) == 50 and not rest.until_met
            stretches = (np.concatenate([first.stretches, rest.stretches]) if first.stretches is not None
                         else np.full(ticks, np.nan))
            got = np.column_stack([np.concatenate([first.positions, rest.positions]),
                                   np.concatenate([first.balls, rest.balls]), stretches])
            assert np.array_equal(got, np.array(expected), equal_nan=True), variant.family
            assert fast.ball_position.tolist() == reference.ball_position.tolist() and fast.tick == reference.tick
            assert np.isnan(fast.string_stretch) == (variant.family == "throw")
            fast.stop_ball()
            alone = fast.track(kp, kd, x_d[:10].tolist(), v_d[:10].tolist(), until)  # lists too
            assert len(alone.commands) == 10 and alone.balls is None and len(asked) == 70
            with pytest.raises(ValueError, match=r"must be \(ticks, 2\), got \(10, 3\)"):
                fast.track(kp, kd, np.zeros((10, 3)), v_d[:10])  # not read as 15 (x, z) pairs
            assert fast.tick == reference.tick + 10


def test_bad_configuration_is_rejected():
    with pytest.raises(ValueError, match="whole multiple"):
        PhysicsConfig(physics_rate=250.0, control_rate=120.0)
    with pytest.raises(ValueError, match="max_speed"):
        ArmLimits(max_speed=-1.0)
    with pytest.raises(ValueError, match="workspace_x"):
        ArmLimits(workspace_x=(0.1, 0.5))
    with ArmWorld() as world:
        world.reset(TaskVariant("reach", (0.0, 0.0)).scene())
        with pytest.raises(ValueError, match="no ball"):
            world.place_ball((0.0, 0.0))


def test_home_is_above_the_ground():
    assert HOME_HEIGHT == 1.0
