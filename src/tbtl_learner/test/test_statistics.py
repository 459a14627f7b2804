"""The study's statistics against hand-computed values."""

import numpy as np
import pytest

from tbtl_learner.study.statistics import bootstrap_interval, holm, paired_test, success_auc, unit_outcomes


def test_success_auc_is_the_area_under_the_incumbents_step_curve():
    # target 0 succeeds from rollout 40 on, target 1 from 80 to 120 then not (an incumbent can be replaced)
    curve = [(20, [False, False]), (40, [True, False]), (80, [True, True]), (120, [True, False])]
    assert success_auc(curve, 0, 200) == pytest.approx((200 - 40) / 200)
    assert success_auc(curve, 1, 200) == pytest.approx((120 - 80) / 200)


def test_unit_outcomes_split_a_run_by_target():
    row = {"seed": 3, "targets": 2, "final_success": [True, False], "final_in_cup": [False, False],
           "task_total_cost": [-300.0, 50.0], "task_rollouts": [30, 25],
           "task_success_curve": [(10, [True, False]), (55, [True, False])]}
    a, b = unit_outcomes(row, 55)
    assert a["key"] == (3, 0) and a["success"] == 1.0 and a["cost_per_rollout"] == -10.0
    assert a["auc"] == pytest.approx(45 / 55)  # nothing is known to succeed before the first generation ends
    assert b["key"] == (3, 1) and b["in_cup"] == 0.0 and b["cost_per_rollout"] == 2.0 and b["auc"] == 0.0


def test_wilcoxon_matches_the_exact_signed_rank_distribution():
    """Five differences of one sign: the exact two-sided p is 2 / 2^5."""
    a = {(0, k): {"c": float(k)} for k in range(5)}
    b = {(0, k): {"c": float(2 * k + 1)} for k in range(5)}
    test = paired_test(a, b, "c")
    assert test["n"] == 5 and test["mean_difference"] == pytest.approx(-3.0)
    assert test["p"] == pytest.approx(2 / 32)
    assert paired_test(a, a, "c")["p"] == 1.0  # nothing tells them apart
    assert paired_test(a, {(1, 0): {"c": 0.0}}, "c")["n"] == 0  # no common units


def test_bootstrap_interval_holds_the_mean_and_is_fixed_by_its_seed():
    x = np.random.default_rng(1).normal(5.0, 1.0, 40)
    mean, low, high = bootstrap_interval(x)
    assert low < mean < high and mean == pytest.approx(x.mean())
    assert high - low == pytest.approx(2 * 1.96 * x.std(ddof=1) / np.sqrt(40), rel=0.25)  # the normal approximation
    assert bootstrap_interval(x) == (mean, low, high)
    assert bootstrap_interval([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)


def test_holm_rejects_in_order_until_the_first_failure():
    # thresholds for 4 tests: 0.0125, 0.0167, 0.025, 0.05
    assert holm([0.01, 0.04, 0.015, 0.03]) == [True, False, True, False]
    assert holm([0.2, 0.001]) == [False, True]


def test_competitors_run_apart_are_merged_into_the_study():
    from tbtl_learner.study.report import merged_studies

    scale = {"seeds": [2, 3], "budget": 1500}
    main = {"scale": scale, "families": ["bic"], "methods": ["tensor"], "source_success": {"bic": {"rbf_pd": 1.0}},
            "runs": [{"method": "tensor"}], "wall_s": 10.0}
    extra = {"scale": scale, "families": ["bic"], "methods": ["tensor", "ella"],
             "source_success": {"bic": {"ella": 0.5}}, "runs": [{"method": "tensor"}, {"method": "ella"}],
             "wall_s": 5.0}
    both = merged_studies(main, extra)
    assert both["methods"] == ["tensor", "ella"] and both["runs"] == [{"method": "tensor"}, {"method": "ella"}]
    assert both["source_success"] == {"bic": {"rbf_pd": 1.0, "ella": 0.5}} and both["wall_s"] == 15.0
    with pytest.raises(ValueError, match="seeds or budget"):
        merged_studies(main, {**extra, "scale": {"seeds": [0], "budget": 1500}})
