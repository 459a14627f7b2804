"""Tuning records (tbtl_learner.study.tuning): held-out seeds only, and a finished journal runs nothing."""

import json

import pytest

from tbtl_learner.study import tuning


def test_the_study_seeds_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"seeds \[2\] are the study's"):
        tuning.tune(tmp_path, {"scratch": ("scratch", {})}, seeds=(0, 2))


def test_a_finished_journal_is_returned_without_running_anything(tmp_path, monkeypatch):
    def no_evaluator(*args, **kwargs):
        raise AssertionError("a finished record started an evaluator")

    monkeypatch.setattr(tuning, "make_evaluator", no_evaluator)
    rows = [{"variant": "scratch", "source": "-", "target": "throw", "seed": s, "success_rate": 0.5} for s in (0, 1)]
    rows += [{"variant": "wide", "source": "reach", "target": "throw", "seed": s, "success_rate": 0.0} for s in (0, 1)]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    variants = {"scratch": ("scratch", {}), "wide": ("shaped", {"sigma_l": 0.5})}
    assert tuning.tune(tmp_path, variants, seeds=(0, 1), pairs=[("reach", "throw")]) == rows
    with pytest.raises(AssertionError, match="started an evaluator"):  # one unit missing: it would run
        tuning.tune(tmp_path, variants, seeds=(0, 1), pairs=[("reach", "throw"), ("bic", "throw")])


def test_a_line_cut_by_a_kill_is_run_again_not_a_crash(tmp_path, monkeypatch):
    def no_evaluator(*args, **kwargs):
        raise AssertionError("the cut run would be run again")

    monkeypatch.setattr(tuning, "make_evaluator", no_evaluator)
    whole = {"variant": "scratch", "source": "-", "target": "throw", "seed": 0, "success_rate": 0.5}
    (tmp_path / "runs.jsonl").write_text(json.dumps(whole) + "\n" + json.dumps({**whole, "seed": 1})[:30])
    with pytest.raises(AssertionError, match="run again"):  # not a JSONDecodeError on the cut line
        tuning.tune(tmp_path, {"scratch": ("scratch", {})}, seeds=(0, 1), pairs=[("reach", "throw")])
    assert tuning.tune(tmp_path, {"scratch": ("scratch", {})}, seeds=(0,), pairs=[("reach", "throw")]) == [whole]
