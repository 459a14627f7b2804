"""The frozen evaluation's protocol and its run-level tests, against hand-counted values."""

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from tbtl_learner.core.methods import RUN_FIELDS, ShapedConfig, method_config
from tbtl_learner.study.evaluation import Protocol, evaluation_markdown, one_sided_lower, run_level_tests
from tbtl_learner.study.schema import NAMES
from tbtl_sim.core.families import ALL_FAMILIES
from tbtl_sim.core.tasks import target_variants

PAIRS = (("reach", "throw"), ("throw", "throw"))


def protocol(**changes) -> Protocol:
    fields = {"name": "test", "generator_seed": 99, "seeds": tuple(range(10)), "targets": 4, "budget": 100,
              "methods": {"ours": ["shaped", {}], "scratch": ["scratch", {}], "tensor": ["tensor", {}]},
              "ours": "ours", "versus": ("scratch", "tensor"), "pairs": PAIRS}
    return Protocol(**{**fields, **changes})


def test_a_draw_is_its_own():
    with pytest.raises(ValueError, match="other experiments use"):
        protocol(generator_seed=1)  # the study's and tuning's targets
    with pytest.raises(ValueError, match="not among"):
        protocol(versus=("direct",))
    p = protocol()
    draws = [p.draw("throw", s) for s in p.seeds]
    assert all(len(d) == 4 for d in draws)
    parameters = [v.parameters for d in draws for v in d]
    assert len(set(parameters)) == 40  # seeds learn disjoint targets
    assert not set(parameters) & {v.parameters for v in target_variants("throw")}
    assert p.draw("throw", 3) == protocol().draw("throw", 3)
    with pytest.raises(ValueError, match="unknown skill family 'juggle'"):
        protocol(pairs=(("juggle", "throw"),))
    assert protocol(pairs=(("strike", "throw"), ("cast", "strike"), ("reach", "cast"))).source_families == (
        "reach", "cast", "strike")
    assert set(NAMES) == set(ALL_FAMILIES)  # every family has its name in the tables


def test_protocol_round_trips_through_its_file(tmp_path):
    p = protocol()
    (tmp_path / "protocol.json").write_text(json.dumps({**p.__dict__}))
    assert Protocol.load(tmp_path) == p
    # Scratch runs once per target family and seed, the others once per pair and seed
    assert len(p.runs()) == 2 * 10 + 2 * 10 + 1 * 10


def test_one_sided_wilcoxon_exact_values():
    # all ten differences negative: the smallest exact one-sided p for n = 10, 1 / 2^10
    assert one_sided_lower(-np.arange(1, 11)) == pytest.approx(1 / 1024)
    # one positive difference with the largest rank (W+ = 10): 43 of the 1024 sign patterns have W+ <= 10
    # (the subsets of {1..10} summing to at most 10: 1+1+1+2+2+3+4+5+6+8+10)
    assert one_sided_lower([*-np.arange(1, 10), 10]) == pytest.approx(43 / 1024)
    assert one_sided_lower(np.zeros(5)) == 1.0


def rows_for(label, source, target, costs, success=1.0):
    return [{"method": label, "source": source, "target": target, "seed": s, "rollouts": 100,
             "total_cost": 100 * c, "success": [success] * 4, "task_total_cost": [25 * c] * 4,
             "task_rollouts": [25] * 4} for s, c in enumerate(costs)]


def test_run_level_tests_pair_by_seed_and_correct_over_pairs():
    p = protocol()
    base = np.arange(10.0)
    rows = (rows_for("ours", "reach", "throw", base - 1) + rows_for("ours", "throw", "throw", base + 0.5, 0.75)
            + rows_for("scratch", "-", "throw", base) + rows_for("tensor", "reach", "throw", base + 3)
            + rows_for("tensor", "throw", "throw", base[::-1]))
    table = run_level_tests(p, rows)
    first, second = table
    assert first["success"][0] == 1.0 and second["success"][0] == 0.75
    # Scratch's runs are shared by both pairs of its target
    assert first["versus"]["scratch"]["mean_difference"] == pytest.approx(-1.0)
    assert first["versus"]["scratch"]["p"] == pytest.approx(1 / 1024) and first["versus"]["scratch"]["holm_rejects"]
    assert second["versus"]["scratch"]["mean_difference"] == pytest.approx(0.5)
    assert not second["versus"]["scratch"]["holm_rejects"]
    # against Tensor on the second pair, seed by seed: d = 2s + 0.5 - 9, 5 negative and 5 positive
    assert not second["versus"]["tensor"]["holm_rejects"]
    text = evaluation_markdown(p, rows)
    assert "Ours at >= 90% success: 1 of 2 pairs." in text
    assert "Significantly cheaper than every one of scratch, tensor (Holm over the 2 pairs per method): 1 of 2" in text
    # every method's success per pair: Scratch's runs (success 1.0) serve both pairs of its target
    assert "| Reach -> Throw | 100% | 100% | 100% |" in text and "| Throw -> Throw | 75% | 100% | 100% |" in text


def test_shapeds_defaults_are_the_evaluated_v2():
    """``method_config("shaped")`` is the ours that the committed evaluation froze, option for option (the run's
    own options aside): a change of Shaped's defaults is a new version, to be evaluated on a new draw."""
    root = Path(__file__).resolve().parents[3] / "results" / "evaluation"
    for folder in ("shaped_v2_draw_1223", "shaped_v2_strike_draw_1224"):
        protocol = Protocol.load(root / folder)
        method, options = protocol.methods[protocol.ours]
        assert method == "shaped"
        assert asdict(method_config("shaped")) == {k: v for k, v in options.items() if k not in RUN_FIELDS
                                                   and k not in ShapedConfig.RETIRED}, folder
        for option in set(options) & set(ShapedConfig.RETIRED):  # named by the first protocol, at the kept value
            assert options[option] == ShapedConfig.RETIRED[option][0], (folder, option)
