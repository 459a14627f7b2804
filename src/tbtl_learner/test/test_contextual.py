"""Contextual task weights (tbtl_learner.core.contextual): the regressions against hand-built policies."""

import numpy as np
import pytest

from tbtl_learner.core.artifacts import load_contextual, save_contextual
from tbtl_learner.core.contextual import fit_contextual, leave_one_out, normalised_parameters
from tbtl_learner.core.policy_classes import POLICY_CLASSES
from tbtl_sim.core.episode import EpisodeResult
from tbtl_sim.core.tasks import TaskVariant, source_variants, target_variants

RBF_PD = POLICY_CLASSES["rbf_pd"]

DIRECTION_X = np.zeros(RBF_PD.shape)
DIRECTION_X[3:8, 0] = 0.2  # m: a bump of Theta, x actuator
DIRECTION_Z = np.zeros(RBF_PD.shape)
DIRECTION_Z[10:14, 1] = -0.1


def linear_policy(variant: TaskVariant) -> np.ndarray:
    """A policy linear in the normalised task parameters (inside the stable gains: no repair)."""
    c = normalised_parameters("reach", [variant])[0]
    return RBF_PD.default + c[0] * DIRECTION_X + c[1] * DIRECTION_Z


class _MatchEvaluator:
    """Success iff a job's W is within 1e-3 (max abs) of ``truth(variant)``; cost = that distance."""

    def __init__(self, truth) -> None:
        self.truth = truth
        self.jobs = 0

    def evaluate(self, jobs):
        self.jobs += len(jobs)
        out = []
        for j in jobs:
            miss = float(np.abs(j.weights - self.truth(j.variant)).max())
            out.append(EpisodeResult(j.variant.family, miss, 0.0, miss, miss < 1e-3, False, miss, miss, 600))
        return out


def test_normalised_parameters_use_the_family_ranges():
    # reach: target_x in [-0.5, 0.5], target_z in [-0.4, 0.4]
    c = normalised_parameters("reach", [TaskVariant("reach", (0.0, -0.4)), TaskVariant("reach", (0.25, 0.2))])
    assert np.allclose(c, [[0.5, 0.0], [0.75, 0.75]])


def test_nearest_and_linear_leave_one_out_by_hand():
    c = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.9, 0.9]])
    y = np.array([[1.0], [3.0], [5.0], [7.0]])
    # nearest of (0,0) among the others is (1,0) (distance 1, tie with (0,1): the first); of (0.9,0.9): (1,0)
    assert np.allclose(leave_one_out("nearest", c, y)[:, 0], [3.0, 7.0, 7.0, 3.0])
    # an exactly linear y = 1 + 2 c1 + 4 c2 is predicted exactly when left out (no ridge)
    y = 1 + 2 * c[:, :1] + 4 * c[:, 1:]
    assert np.allclose(leave_one_out("linear", c, y, ridge=0.0), y)


def test_the_kernel_regression_interpolates_its_tasks_and_falls_back_to_the_mean_far_away():
    c = np.array([[0.1, 0.1], [0.5, 0.9], [0.9, 0.2]])
    y = np.array([[1.0, 0.0], [0.0, 2.0], [4.0, 4.0]])
    from tbtl_learner.core.contextual import _predict

    assert np.allclose(_predict("kernel", c, y, c, 1e-9, 0.2), y, atol=1e-6)
    assert np.allclose(_predict("kernel", c, y, np.array([[50.0, 50.0]]), 1e-9, 0.2), y.mean(axis=0))


def test_the_selection_rule_picks_the_regression_that_solves_the_left_out_tasks():
    """Sources linear in c: only the linear regression predicts a left-out source exactly, so it wins; the rule
    spends 3 x 16 rollouts; the zero-shot policy of an unseen variant is then the true one."""
    variants = source_variants("reach", 16)
    evaluator = _MatchEvaluator(linear_policy)
    contextual = fit_contextual("reach", variants, np.array([linear_policy(v) for v in variants]), evaluator)
    assert contextual.regression == "linear" and evaluator.jobs == 48 == contextual.selection["rollouts"]
    assert contextual.selection["candidates"]["linear"]["loo_success"] == 1.0
    assert contextual.selection["candidates"]["nearest"]["loo_success"] == 0.0
    unseen = target_variants("reach", 3)
    assert np.allclose(contextual.weights_for(unseen), [linear_policy(v) for v in unseen], atol=2e-3)


def test_the_nearest_task_wins_where_the_policies_are_not_smooth_in_c():
    """Each source's policy is its own (not a function a smooth fit recovers); success only at the exact policy
    of a task's nearest source: the rule picks nearest."""
    variants = source_variants("reach", 8)
    rng = np.random.default_rng(0)
    policies = np.array([RBF_PD.default + 0.05 * rng.standard_normal(RBF_PD.shape)
                         for _ in variants])
    policies[:, -2:, :] = RBF_PD.default[-2:, :]  # keep the gains: no repair
    c = normalised_parameters("reach", variants)

    def nearest_truth(variant):
        q = normalised_parameters("reach", [variant])[0]
        d = ((c - q) ** 2).sum(axis=1)
        d[d < 1e-12] = np.inf  # a source itself: the truth is its nearest other source's policy
        return policies[int(d.argmin())]

    contextual = fit_contextual("reach", variants, policies, _MatchEvaluator(nearest_truth))
    assert contextual.regression == "nearest"


def test_contextual_weights_save_load_and_refuse_another_family(tmp_path):
    variants = source_variants("reach", 6)
    contextual = fit_contextual("reach", variants, np.array([linear_policy(v) for v in variants]),
                                _MatchEvaluator(linear_policy))
    path = save_contextual(contextual, tmp_path / "reach_contextual.npz")
    loaded = load_contextual(path)
    unseen = target_variants("reach", 2)
    assert loaded.regression == contextual.regression and loaded.selection == contextual.selection
    assert np.array_equal(loaded.weights_for(unseen), contextual.weights_for(unseen))
    with pytest.raises(ValueError, match="a bic variant asked of the reach contextual weights"):
        loaded.weights_for(target_variants("bic", 1))
    with pytest.raises(ValueError, match="at least 3 tasks"):
        fit_contextual("reach", variants[:2], np.array([linear_policy(v) for v in variants[:2]]),
                       _MatchEvaluator(linear_policy))


def test_of_two_policy_sets_for_the_same_tasks_the_one_the_left_out_tasks_confirm_wins():
    """The same 12 tasks as a smooth set (linear in c, as imitation policies are) and a rough one (each policy
    moved on its own, as refinement does); success only at the linear truth: the smooth set wins, whichever
    order the sets come in; each set's candidates are recorded and the rollouts of both counted."""
    from tbtl_learner.core.contextual import fit_contextual_sets

    variants = source_variants("reach", 12)
    smooth = np.array([linear_policy(v) for v in variants])
    rough = smooth.copy()
    rough[:, :26, :] += 0.02 * np.random.default_rng(1).standard_normal((12, 26, 2))
    for sets in ({"rough": rough, "smooth": smooth}, {"smooth": smooth, "rough": rough}):
        evaluator = _MatchEvaluator(linear_policy)
        contextual = fit_contextual_sets("reach", variants, sets, evaluator)
        assert contextual.selection["policy_set"] == "smooth" and contextual.regression == "linear"
        unseen = target_variants("reach", 3)
        assert np.allclose(contextual.weights_for(unseen), [linear_policy(v) for v in unseen], atol=2e-3)
        assert set(contextual.selection["sets"]) == {"rough", "smooth"}
        assert np.array_equal(contextual.neighbours[0], contextual.search_weights)  # the chosen set first
        assert np.allclose(contextual.neighbours[1], ((rough - RBF_PD.default) / RBF_PD.row_scales).reshape(12, -1))
        assert contextual.selection["sets"]["rough"]["linear"]["loo_success"] == 0.0
        assert evaluator.jobs == 2 * 3 * 12 == contextual.selection["rollouts"]
    with pytest.raises(ValueError, match="at least one set"):
        fit_contextual_sets("reach", variants, {}, _MatchEvaluator(linear_policy))


def test_starts_for_gives_w_of_c_then_the_nearest_learned_tasks_policies_each_set_in_turn(tmp_path):
    """Three learned reach tasks at x = -0.5, 0, 0.5 (normalised 0, 0.5, 1), two policy sets A (chosen) and B; a
    variant at x = 0.1 (normalised 0.6) is nearest to task 1, then 2, then 0. Nearest regression: W(c) is A's
    task 1, so the starts are A1, B1, A2, B2, A0 (A1 not twice); saved and loaded, the same."""
    from tbtl_learner.core.contextual import ContextualWeights

    learned = [TaskVariant("reach", (x, 0.0)) for x in (-0.5, 0.0, 0.5)]
    sets = np.zeros((2, 3, RBF_PD.default.size))
    sets[0, :, 0] = [0.1, 0.2, 0.3]  # A: Theta[0, 0] of 0.1, 0.2, 0.3 search units
    sets[1, :, 0] = [-0.1, -0.2, -0.3]  # B
    contextual = ContextualWeights("reach", "nearest", normalised_parameters("reach", learned), sets[0],
                                   neighbours=sets)
    query = [TaskVariant("reach", (0.1, 0.0))]
    theta = contextual.starts_for(query, 5)[0, :, 0, 0] - RBF_PD.default[0, 0]
    assert np.allclose(theta / RBF_PD.row_scales[0, 0], [0.2, -0.2, 0.3, -0.3, 0.1])
    assert np.array_equal(contextual.starts_for(query, 1)[:, 0], contextual.weights_for(query))
    loaded = load_contextual(save_contextual(contextual, tmp_path / "c.npz"))
    assert np.array_equal(loaded.starts_for(query, 6), contextual.starts_for(query, 6))
    with pytest.raises(ValueError, match="7 starts asked, but the 2 policy set"):
        contextual.starts_for(query, 7)
    same = sets.copy()
    same[1, 2] = same[0, 2]  # task 2's policy the same in both sets (refinement left it): tried once
    twin = ContextualWeights("reach", "nearest", contextual.parameters, same[0], neighbours=same)
    assert np.allclose((twin.starts_for(query, 4)[0, :, 0, 0] - RBF_PD.default[0, 0]) / RBF_PD.row_scales[0, 0],
                       [0.2, -0.2, 0.3, 0.1])
    alone = ContextualWeights("reach", "nearest", contextual.parameters, sets[0])  # no other set: A's alone
    assert np.allclose((alone.starts_for(query, 3)[0, :, 0, 0] - RBF_PD.default[0, 0]) / RBF_PD.row_scales[0, 0],
                       [0.2, 0.3, 0.1])


class _ScriptedEvaluator:
    """Each job's (cost, success) from ``outcomes`` in job order, batch after batch."""

    def __init__(self, outcomes) -> None:
        self.outcomes = list(outcomes)

    def evaluate(self, jobs):
        taken, self.outcomes = self.outcomes[:len(jobs)], self.outcomes[len(jobs):]
        return [EpisodeResult(j.variant.family, cost, 0.0, cost, ok, False, float("nan"), 0.0, 600)
                for j, (cost, ok) in zip(jobs, taken)]

    def interrupt(self):
        pass


def test_the_turn_counter_counts_rollouts_to_the_share_in_turn_over_the_tasks():
    """Hand-counted: a batch of 2 tasks x 2 rollouts, job order task-major (as one ES per task asks). In turn
    the order is (a0, b0, a1, b1): a succeeding on a0 and b on b0 is all tasks at rollout 2 (b0 is the 3rd
    job); a later batch counts on from the rollouts used. The incumbent rule: a lower-cost unsuccessful
    rollout replaces a success; a failed rollout (NaN cost) is never an incumbent."""
    from tbtl_learner.core.evaluation import RolloutJob
    from tbtl_learner.study.contextual import TurnCounter

    a, b = target_variants("reach", 2)
    w = RBF_PD.default
    batch = [RolloutJob(a, w), RolloutJob(a, w), RolloutJob(b, w), RolloutJob(b, w)]
    counter = TurnCounter(_ScriptedEvaluator([(3.0, True), (9.0, False), (4.0, True), (9.0, False)]), [a, b], 1.0)
    counter.evaluate(batch)
    assert counter.reached_at == 2 and counter.used == 4  # in job order it would be 3 (a0, a1, b0)
    late = TurnCounter(_ScriptedEvaluator([(3.0, True), (9.0, False), (9.0, False), (9.0, False),
                                           (9.0, False), (2.0, True)]), [a, b], 1.0)
    late.evaluate(batch)  # a solved, b not
    late.evaluate([RolloutJob(a, w), RolloutJob(b, w)])  # b on the 2nd rollout of the next batch
    assert late.reached_at == 6
    failed = TurnCounter(_ScriptedEvaluator([(float("nan"), True), (6.0, True)]), [a, b], 1.0)
    failed.evaluate([RolloutJob(a, w), RolloutJob(b, w)])  # a's rollout failed (NaN cost): not its incumbent
    assert failed.reached_at is None and failed.best_success.tolist() == [False, True]
    half = TurnCounter(_ScriptedEvaluator([(5.0, True), (6.0, False), (1.0, False), (2.0, True)]), [a, b], 0.5)
    half.evaluate([RolloutJob(a, w), RolloutJob(b, w)])
    assert half.reached_at == 1  # a's first rollout alone is half of the tasks
    replaced = TurnCounter(_ScriptedEvaluator([(5.0, True), (6.0, False), (1.0, False), (2.0, True)]), [a, b], 1.0)
    replaced.evaluate([RolloutJob(a, w), RolloutJob(b, w)])  # a solved, b not
    replaced.evaluate([RolloutJob(a, w), RolloutJob(b, w)])  # a's success replaced by a cheaper failure, b solved
    assert replaced.reached_at is None and replaced.best_success.tolist() == [False, True]
