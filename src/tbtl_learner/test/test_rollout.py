"""In-process rollouts: deterministic, seeded, and the ball's mass matters."""

import dataclasses
import json

import numpy as np
import pytest

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_policy.core.network import RbfPdPolicy
from tbtl_sim.core.episode import TickByTick, run_episode
from tbtl_sim.core.tasks import TaskVariant, source_variants


@pytest.fixture(scope="module")
def rollout():
    r = InProcessRollout()
    yield r
    r.close()


def random_weights(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = np.zeros((28, 2))
    w[:26] = rng.normal(0.0, 0.1, (26, 2))
    w[26], w[27] = 200.0, 25.0
    return w


def same_result(a, b) -> bool:
    """Field-by-field equality in which NaN equals NaN (e.g. match_time when heights never matched)."""
    return all(
        x == y or (isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y))
        for x, y in zip(dataclasses.astuple(a), dataclasses.astuple(b))
    )


@pytest.mark.parametrize("family", ["reach", "throw", "bic", "cast"])
def test_same_input_same_trajectory(rollout, family):
    variants = source_variants(family, 2)
    w = random_weights(1)
    first = rollout(variants[0], w)
    rollout(variants[1], random_weights(2))  # an episode in between changes nothing
    again = rollout(variants[0], w)
    fresh = InProcessRollout()(variants[0], w)
    for other in (again, fresh):
        assert same_result(other.result, first.result)
        for name in ("ee_position", "ball_position", "string_stretch", "actions"):
            assert np.array_equal(getattr(other.trajectory, name), getattr(first.trajectory, name), equal_nan=True)


def test_observation_noise_is_seeded(rollout):
    variant = source_variants("reach", 1)[0]
    w = random_weights(3)
    a = rollout(variant, w, seed=5, observation_noise=0.01)
    b = rollout(variant, w, seed=5, observation_noise=0.01)
    c = rollout(variant, w, seed=6, observation_noise=0.01)
    assert a.result.cost == b.result.cost != c.result.cost
    assert rollout(variant, w).result.cost != a.result.cost


def test_ball_mass_changes_the_outcome(rollout):
    w = random_weights(4)
    light = rollout(TaskVariant("bic", (0.35, 0.03)), w).trajectory
    heavy = rollout(TaskVariant("bic", (0.35, 0.15)), w).trajectory
    # The heavier ball stretches the elastic string more and follows another path.
    assert np.nanmax(heavy.string_stretch) > np.nanmax(light.string_stretch) + 0.005
    assert np.max(np.abs(heavy.ball_position - light.ball_position)) > 0.01


def test_trajectory_shapes(rollout):
    ep = rollout(source_variants("cast", 1)[0], random_weights(5), duration=1.0)
    t = ep.trajectory
    assert ep.result.ticks == 120 and t.times.shape == (121,) and t.actions.shape == (120, 2)
    assert t.ee_position.shape == t.ball_position.shape == (121, 2) and t.string_taut.dtype == bool
    with pytest.raises(ValueError, match="duration"):
        rollout(source_variants("cast", 1)[0], random_weights(5), duration=-1.0)


def test_brake_to_rest_stops_the_arm_with_safe_stop_ticks():
    from tbtl_sim.core.episode import EpisodeRecorder
    from tbtl_sim.core.physics import ArmWorld

    with ArmWorld() as world:
        recorder = EpisodeRecorder(world, source_variants("reach", 1)[0], duration=1.0)
        for _ in range(10):
            recorder.step(np.array([40.0, 0.0]))
        speed = float(world.ee_velocity[0])
        assert speed > 3.0
        ticks = recorder.brake_to_rest()
        # At most max_acceleration of braking: speed / (40 m/s^2 * dt) ticks, rounded up.
        assert ticks == int(np.ceil(speed / (40.0 * world.config.control_period) - 1e-9))
        assert world.ee_velocity.tolist() == [0.0, 0.0]
        assert recorder.command_timeouts == ticks


def test_results_equal_the_golden_episodes(rollout):
    """The hot path's speed-ups change no result: the trajectories recorded by the reference code
    (src/tbtl_learner/test/make_golden_episodes.py: catches, basket throws, touches, random motion) are reproduced
    bit for bit, in an order that interleaves scenes."""
    from make_golden_episodes import OUT, trajectory_digest

    records = json.loads(OUT.read_text())
    for record in records[::-1] + records:
        variant = source_variants(record["family"])[record["source_index"]]
        episode = rollout(variant, np.array(record["weights"]))
        assert episode.result.cost == record["cost"], record["family"]
        assert episode.result.success == record["success"]
        assert trajectory_digest(episode.trajectory) == record["digest"], record["family"]


def test_stopping_the_ball_at_the_catch_time_changes_no_cost_or_success(rollout):
    """stop_ball_at_catch: a catch family's ball leaves the simulation once it first descends through the rim height
    (t_m); J and everything it is made of are unchanged, to the bit, on the golden episodes (catches, basket throws,
    misses) and on random policies, while the end-effector's trajectory is the same and the ball is NaN after t_m;
    in_cup_at_end and end_distance are then unknown (``ball_to_end`` False). Reach (no ball) is not affected."""
    from make_golden_episodes import OUT

    records = json.loads(OUT.read_text())
    episodes = [(source_variants(r["family"])[r["source_index"]], np.array(r["weights"])) for r in records]
    episodes += [(v, random_weights(seed)) for seed in range(9) for v in source_variants(("throw", "bic", "cast")[seed % 3], 3)]
    stopped = 0
    for variant, w in episodes:
        full, lazy = rollout(variant, w), rollout(variant, w, stop_ball_at_catch=True)
        a, b = full.result, lazy.result
        unknown = dict(in_cup_at_end=False, end_distance=float("nan"), ball_to_end=False)  # all else as the full one
        assert same_result(a if b.ball_to_end else dataclasses.replace(a, **unknown), b), (variant, a, b)
        assert np.array_equal(full.trajectory.ee_position, lazy.trajectory.ee_position)
        assert np.array_equal(full.trajectory.actions, lazy.trajectory.actions)
        if variant.family == "reach" or not a.heights_matched:
            assert b.ball_to_end
            continue
        stopped += 1
        k = int(np.ceil(a.match_time / rollout.control_period))  # the tick at or below the rim: the last recorded
        ball = lazy.trajectory.ball_position
        assert not b.ball_to_end
        assert np.array_equal(ball[:k + 1], full.trajectory.ball_position[:k + 1]) and np.isnan(ball[k + 1:]).all()
    assert stopped >= 10


class _PlanWithGaps(RbfPdPolicy):
    """An RBF+PD network whose plan is NaN at a few ticks (the watchdog's safe stop takes those)."""

    def start(self, times):
        super().start(times)
        self._desired_position[[40, 41, 300]] = np.nan


@pytest.mark.parametrize("family", ["reach", "throw", "bic", "cast"])
@pytest.mark.parametrize("stop_ball_at_catch", [True, False])
def test_an_episode_in_the_float_loop_runs_the_same_as_tick_by_tick(rollout, family, stop_ball_at_catch):
    """run_episode runs a PD tracking law's ticks in ArmWorld.track's float loop, the ball's pybullet substeps with
    them while it flies: the episode (result and every recorded array, commands included) equals the one stepped
    tick by tick, with the ball to the end or stopped at t_m, also when non-finite commands (a plan with gaps)
    interrupt it and the watchdog brakes."""
    from make_golden_episodes import OUT

    world = rollout.world
    cases = [(source_variants(family)[r["source_index"]], np.array(r["weights"]))
             for r in json.loads(OUT.read_text()) if r["family"] == family]  # catches and misses
    cases = cases[:1] + cases + [(v, random_weights(seed)) for seed, v in enumerate(source_variants(family, 2))]
    stopped = 0
    for i, (variant, w) in enumerate(cases):
        make = _PlanWithGaps if i == 0 else RbfPdPolicy
        fast = run_episode(world, variant, make(w, rollout.control_period), stop_ball_at_catch=stop_ball_at_catch)
        slow = run_episode(world, variant, TickByTick(make(w, rollout.control_period)),
                           stop_ball_at_catch=stop_ball_at_catch)
        assert same_result(fast.result, slow.result), (variant, fast.result, slow.result)
        for name in ("times", "ee_position", "ee_velocity", "ball_position", "ball_velocity", "string_stretch",
                     "actions", "commands"):
            assert np.array_equal(getattr(fast.trajectory, name), getattr(slow.trajectory, name), equal_nan=True), name
        if i == 0:
            assert fast.result.command_timeouts == 3
        stopped += not fast.result.ball_to_end
    assert len(cases) >= 4
    assert stopped >= 2 if stop_ball_at_catch and family != "reach" else stopped == 0
