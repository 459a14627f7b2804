"""The contract every registered learning method keeps (as dm_control's suite test does for its domains): a method
is tested here the moment it is registered."""

import dataclasses
import pickle

import numpy as np
import pytest

from tbtl_learner.core.methods import CHECKPOINT_VERSION, METHODS, LearningRun, configure, method_config, needs_sources, new_run
from tbtl_learner.core.policy_classes import POLICY_CLASSES
from tbtl_learner.core.sources import imitation_sources
from tbtl_sim.core.episode import EpisodeResult
from tbtl_sim.core.tasks import source_variants, target_variants

RBF_PD = POLICY_CLASSES["rbf_pd"]
BUDGET = 157  # no multiple of any generation size: every method's last generation is cut


class GoalEvaluator:
    """No physics: J = squared distance of W to a goal in search units; success within a radius; a failed rollout
    (NaN) every ``fail_every``-th job, so the failure path is in every run."""

    def __init__(self, goal: np.ndarray, radius: float = 2.0, fail_every: int = 23) -> None:
        self.goal, self.radius, self.fail_every, self.jobs = goal, radius, fail_every, 0

    def evaluate(self, jobs):
        results = []
        for j in jobs:
            self.jobs += 1
            d = float((((j.weights - self.goal) / RBF_PD.row_scales) ** 2).sum())
            cost = float("nan") if self.jobs % self.fail_every == 0 else d
            results.append(EpisodeResult(j.variant.family, cost, 0.0, cost, d < self.radius, True, 1.0, d, 600))
        return results


def setting(name: str):
    """(targets, sources, start_weights) a method runs on: the sources' own tasks for constructive MTL."""
    sources = imitation_sources("reach", 4)
    if name == "mtl":
        return source_variants("reach", 4), sources, None
    return target_variants("reach", 3), (None if name in ("scratch", "latent") else sources), None


def run_of(name: str, **changes) -> LearningRun:
    targets, sources, starts = setting(name)
    return new_run(name, targets, sources, starts, budget=BUDGET, seed=1, **changes)


def goal() -> np.ndarray:
    return RBF_PD.repair(imitation_sources("reach", 4).source_weights[2])[0]


@pytest.mark.parametrize("name", sorted(METHODS))
def test_a_method_spends_exactly_its_budget_and_its_last_generation_is_cut(name):
    run, evaluator = run_of(name), GoalEvaluator(goal())
    sizes = []
    while not run.finished:
        before = run.rollouts_used
        run.step(evaluator)
        sizes.append(run.rollouts_used - before)
    result = run.result()
    assert result.rollouts_used == sum(sizes) == BUDGET == int(result.task_rollouts.sum())
    assert sizes[-1] < max(sizes)  # the cut generation
    assert run.step(evaluator) is None  # nothing more is spent
    assert result.failed_rollouts == BUDGET // 23 and np.isfinite(result.total_cost)


@pytest.mark.parametrize("name", sorted(METHODS))
def test_a_method_is_deterministic(name):
    a, b = (run_of(name).run(GoalEvaluator(goal())) for _ in range(2))
    assert np.array_equal(a.weights, b.weights) and a.total_cost == b.total_cost
    assert [p.mean_cost for p in a.history] == [p.mean_cost for p in b.history]
    c = new_run(name, *setting(name), budget=BUDGET, seed=2).run(GoalEvaluator(goal()))
    assert a.total_cost != c.total_cost  # another seed, another run


@pytest.mark.parametrize("name", sorted(METHODS))
def test_a_method_resumes_from_a_checkpoint_to_the_same_bits(name, tmp_path):
    whole = run_of(name).run(GoalEvaluator(goal()))
    checkpoint = tmp_path / "run.pkl"
    first, evaluator = run_of(name), GoalEvaluator(goal())
    first.run(evaluator, checkpoint, should_stop=lambda: first.generation >= 3)  # "killed" after 3 generations
    resumed = LearningRun.load(checkpoint)
    assert resumed.generation == 3
    rest = resumed.run(evaluator, checkpoint)  # the evaluator's failure count goes on, as a live one would
    assert np.array_equal(rest.weights, whole.weights) and np.array_equal(rest.costs, whole.costs)
    assert rest.total_cost == whole.total_cost and rest.rollouts_used == whole.rollouts_used
    assert [p.mean_cost for p in rest.history] == [p.mean_cost for p in whole.history]


@pytest.mark.parametrize("name", sorted(METHODS))
def test_a_method_refuses_a_bad_config_by_name(name):
    config = method_config(name)
    assert dataclasses.is_dataclass(config) and config == method_config(name)  # frozen defaults
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.validate = None  # noqa: B010  (frozen: the defaults are the method as reported)
    with pytest.raises(ValueError, match=rf"{name} has no option no_such_option; its options: "):
        method_config(name, no_such_option=1)
    numeric = next(f.name for f in dataclasses.fields(config) if f.name.startswith(("sigma", "rank")))
    with pytest.raises(ValueError, match=numeric):
        method_config(name, **{numeric: 0})
    with pytest.raises(ValueError, match="budget must be >= 1 rollout"):
        configure(name, budget=0)


def test_a_retired_option_runs_at_the_value_the_code_kept_and_is_refused_at_another():
    """A frozen protocol names options removed since (Shaped v2: race_smooth_only False, escape_unrewarded 0):
    at those values they change nothing; at another the config names the commit that removed the option."""
    assert method_config("shaped", race_smooth_only=False, escape_unrewarded=0.0, sigma_w=0.4) == \
        method_config("shaped", sigma_w=0.4)
    with pytest.raises(ValueError, match="race_smooth_only was removed in commit 2c7a1aa, which kept it at False"):
        method_config("shaped", race_smooth_only=True)
    with pytest.raises(ValueError, match="tensor has no option race_smooth_only"):
        method_config("tensor", race_smooth_only=False)


@pytest.mark.parametrize("name", sorted(METHODS))
def test_a_method_says_whether_it_needs_sources_and_refuses_to_run_without_them(name):
    """needs_sources is what the study and the learner node read to give a run sources (or none)."""
    targets, sources, _ = setting(name)
    if needs_sources(name):
        with pytest.raises(ValueError, match=f"method {name} needs source policies"):
            new_run(name, targets)
    else:
        assert sources is None and new_run(name, targets).method.phase in ("w", "s")


def test_an_unknown_method_and_missing_sources_are_named():
    with pytest.raises(ValueError, match="unknown method 'magic'; expected one of scratch, direct"):
        method_config("magic")
    with pytest.raises(ValueError, match="method tensor needs source policies"):
        new_run("tensor", target_variants("bic", 1))


def test_a_checkpoint_of_another_format_version_is_refused_with_the_reason(tmp_path):
    run = run_of("scratch")
    run.save(tmp_path / "now.pkl")
    assert LearningRun.load(tmp_path / "now.pkl").config == run.config
    (tmp_path / "v1.pkl").write_bytes(pickle.dumps({"format": "tbtl-learning-run", "version": 1, "run": None}))
    with pytest.raises(ValueError, match=f"format version 1; this tbtl reads version {CHECKPOINT_VERSION}"):
        LearningRun.load(tmp_path / "v1.pkl")
    (tmp_path / "other.pkl").write_bytes(pickle.dumps([1, 2]))
    with pytest.raises(ValueError, match="not a tbtl learning-run checkpoint"):
        LearningRun.load(tmp_path / "other.pkl")
    # a pickle of the single-class learner's checkpoints (a class this tbtl no longer has)
    (tmp_path / "old.pkl").write_bytes(b"ctbtl_learner.core.learning\nTransferLearner\n)\x81.")
    with pytest.raises(ValueError, match="checkpoint of an older tbtl .format version 1"):
        LearningRun.load(tmp_path / "old.pkl")
