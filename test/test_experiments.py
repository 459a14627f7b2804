"""The paper's experiments at the --quick scale: every pair, method and picture, and a report."""

import csv
import json
import os

import pytest
from ros_support import new_domain_id

from tbtl_learner.core.artifacts import load_contextual, load_library
from tbtl_learner.study.cli import main
from tbtl_learner.study.contextual import FINE_TUNE_STARTS
from tbtl_learner.study.schema import QUICK, TRANSFER_METHODS, seed_targets
from tbtl_learner.study.sweep import SWEEP_PAIRS
from tbtl_sim.core.families import FAMILIES

pytestmark = [pytest.mark.e2e, pytest.mark.ros]


def test_quick_study_runs_every_pair_and_method_and_writes_the_report(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(new_domain_id()))  # the validation sample runs real nodes
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    assert main(["all", "--quick", "--out", str(tmp_path), "--cache", str(tmp_path / "sources")]) == 0
    transfer = json.loads((tmp_path / "transfer.json").read_text())
    runs = transfer["runs"]
    # Scratch once per target family; every other method on all 16 pairs.
    assert len(runs) == len(FAMILIES) * (1 + (len(TRANSFER_METHODS) - 1) * len(FAMILIES)) * len(QUICK.seeds)
    assert all(r["rollouts"] == QUICK.budget and sum(r["task_rollouts"]) == QUICK.budget and r["curve"] for r in runs)
    for family in FAMILIES:  # sources refined by constructive MTL, factorised by the rank rule
        info = transfer["sources"][family]
        assert info["refinement"]["rollouts"] == QUICK.refine_budget + QUICK.sources
        assert info["ranks"] == info["rank_rule"]["ranks"] and info["span_angle_to_matrix_deg"] >= 0.0
    keep = json.loads((tmp_path / "keep_in" / "transfer.json").read_text())  # ours on the catching targets
    assert {r["target"] for r in keep["runs"]} == {"bic", "cast"} and {r["method"] for r in keep["runs"]} == {"tensor_keep"}
    for budget in QUICK.sweep_budgets:  # the budget sweep: its pairs, exactly its budget
        swept = json.loads((tmp_path / "sweep" / f"budget_{budget}" / "transfer.json").read_text())
        assert {tuple(p) for p in swept["pairs"]} == set(SWEEP_PAIRS)
        assert swept["runs"] and all(r["rollouts"] == budget for r in swept["runs"])
    with open(tmp_path / "transfer.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 16 * len(TRANSFER_METHODS)
    curriculum = json.loads((tmp_path / "curriculum.json").read_text())
    assert curriculum["runs"][0]["curve_cl"] and curriculum["runs"][0]["curve_nc"]
    ours = json.loads((tmp_path / "curriculum_shaped.json").read_text())  # the curriculum with ours: no NC again
    assert ours["transfer_method"] == "shaped" and ours["runs"][0]["curve_cl"] and "curve_nc" not in ours["runs"][0]
    validation = json.loads((tmp_path / "validation.json").read_text())
    assert validation["count"] == 2 and validation["equal"] == 2  # over ROS == in-process, bit for bit
    report = (tmp_path / "REPORT.md").read_text()
    for claim in ("Tensor reaches >= 90% success on every pair", "Tensor < Matrix < Direct < Scratch",
                  "Tensor wins >= 80%", "CL reaches >= 90% BIC success", "--quick", "Validation over ROS",
                  "Paired tests on mean cost per rollout", "ball in the cup at the end", "Budget sweep",
                  "refined by constructive MTL", "Holm", "Keeping the ball in (ours)", "On a 7-joint arm",
                  "Competitor sources, refined by RL in their own class", "Learning on the arm"):
        assert claim in report
    arm = json.loads((tmp_path / "arm.json").read_text())  # the learned policies on the 7-joint arm
    assert set(arm["families"]) == set(FAMILIES) and all(len(f["policies"]) == QUICK.sources
                                                         for f in arm["families"].values())
    for learning in ("fine_tune", "ours"):  # plain CMA-ES from each failing policy, and ours, on the same budget
        assert set(arm[learning]) == set(FAMILIES) and all(t["rollouts"] <= 40 for t in arm[learning].values())
    contextual = json.loads((tmp_path / "contextual.json").read_text())  # zero-shot W(c), then fine-tuned from it
    for family, f in contextual["families"].items():
        assert len(f["zero_shot"]) == QUICK.contextual_variants and f["regression"] in ("nearest", "linear", "kernel")
        assert f["selection"]["rollouts"] == 2 * 3 * QUICK.sources and len(f["groups"]) == QUICK.contextual_variants
        assert tuple(f["selection"]["sets"]) == ("imitation", "refined")  # both sets fitted, the better kept
        assert f["policy_set"] in f["selection"]["sets"]
        saved = load_contextual(tmp_path / f"contextual_{family}.npz")
        assert saved.family == family and saved.neighbours.shape[:2] == (2, QUICK.sources)  # both sets, for starts_for
    assert contextual["fine_tune_starts"] == FINE_TUNE_STARTS
    library = json.loads((tmp_path / "library.json").read_text())  # the lifelong library, leave one family out
    assert [g["version"] for g in library["growth"]] == [1, 2, 3, 4]
    assert {r["target"] for r in library["runs"]} == set(FAMILIES) and all(
        r["source"] == "library" and r["rollouts"] == QUICK.budget for r in library["runs"])
    assert load_library(tmp_path / "library.npz").task_count == len(FAMILIES) * QUICK.sources
    for section in ("Contextual task weights (ours)", "Lifelong latent-skill library (ours)", "Leave one family out",
                    "Curriculum with Shaped (ours)"):
        assert section in report
    claims = json.loads((tmp_path / "claims.json").read_text())  # the claims as data, each rendered in the report
    assert {c["verdict"] for c in claims} <= {"holds", "does not hold", "better on more pairs", "worse on more pairs",
                                              "tied", "-"}
    assert all(c["claim"] in report for c in claims) and any(c["claim"].startswith("(ours) Shaped") for c in claims)
    for family in FAMILIES:  # competitor sources refined by RL in their own class, with what it cost
        assert set(transfer["sources"][family]["clone_refinement"]) == {"ella", "rbf_ella", "fcnn"}
    for name in ("fig4a_learning_curves", "fig4b_success_and_total_cost", "fig5ab_comparison", "fig5cd_curriculum",
                 "fig6_arm_bic_catch"):
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert "ETA" in out and "rollouts" in out  # progress on the terminal
    # Run again: every run comes from the journal, none is learned again, the results are the same.
    assert main(["transfer", "--quick", "--out", str(tmp_path), "--cache", str(tmp_path / "sources")]) == 0
    assert f"resuming, {len(runs)} runs already done" in capsys.readouterr().out
    assert json.loads((tmp_path / "transfer.json").read_text())["runs"] == runs
    # The report says where it ran and which scale it is from what the study recorded (it hard-coded
    # "2 cores (process pool)" and guessed --quick from the budget).
    assert f"on {os.cpu_count()} cores, process pool (" in report
    assert transfer["scale"]["name"] == "quick"
    full = tmp_path / "as_full"
    full.mkdir()
    transfer["scale"]["name"], transfer["machine"] = "full", "3 cores, Ray (3 actors)"
    (full / "transfer.json").write_text(json.dumps(transfer))
    assert main(["report", "--out", str(full)]) == 0
    report = (full / "REPORT.md").read_text()
    assert "--quick` smoke scale" not in report and "on 3 cores, Ray (3 actors)." in report


def test_seeds_learn_different_targets_of_the_fifty():
    first, second = seed_targets("bic", 4, 0), seed_targets("bic", 4, 1)
    assert len({v.parameters for v in first + second}) == 8


def test_cached_sources_from_other_task_code_are_rebuilt(tmp_path):
    from tbtl_learner.core.artifacts import load_latent_skills, save_latent_skills
    from tbtl_learner.core.sources import imitation_sources, source_fingerprint

    first = imitation_sources("reach", 2, cache=tmp_path)
    path = tmp_path / "reach_imitation_2.npz"
    fingerprint = source_fingerprint("reach", count=2, rank=8)
    assert load_latent_skills(path).metadata["fingerprint"] == fingerprint
    before = path.stat().st_mtime_ns
    imitation_sources("reach", 2, cache=tmp_path)
    assert path.stat().st_mtime_ns == before  # loaded, not rebuilt
    stale = load_latent_skills(path)
    stale.metadata["fingerprint"] = "made-by-old-code"
    stale.source_weights[:] = 0.0
    save_latent_skills(stale, path)
    rebuilt = imitation_sources("reach", 2, cache=tmp_path)
    assert path.stat().st_mtime_ns != before
    assert rebuilt.metadata["fingerprint"] == fingerprint
    assert (rebuilt.source_weights == first.source_weights).all()


def test_the_source_fingerprint_covers_basis_scoring_and_policy_classes(tmp_path, monkeypatch):
    """A stale cache was reused when the network basis, the episode scoring or the policy classes changed:
    the fingerprint hashed only the world, the tasks and the demonstrations."""
    import tbtl_learner.core.sources as sources
    from tbtl_sim.core.physics import PhysicsConfig, StringModel

    files = sources.core_source_files()
    names = {p.name for p in files}
    assert {"network.py", "episode.py", "families.py", "policy_classes.py", "rollout.py", "latent_skills.py"} <= names
    copies = []
    for path in files:
        copy = tmp_path / path.parent.parent.name / path.name
        copy.parent.mkdir(exist_ok=True)
        copy.write_bytes(path.read_bytes())
        copies.append(copy)
    monkeypatch.setattr(sources, "core_source_files", lambda: copies)
    before = sources.source_fingerprint("bic", count=16, rank=8)
    for name in ("network.py", "episode.py", "policy_classes.py"):
        copy = next(c for c in copies if c.name == name)
        copy.write_bytes(copy.read_bytes() + b"# changed")
        assert sources.source_fingerprint("bic", count=16, rank=8) != before, name
        before = sources.source_fingerprint("bic", count=16, rank=8)
    stiffer = PhysicsConfig(string=StringModel(stiffness=200.0))
    assert sources.source_fingerprint("bic", config=stiffer, count=16, rank=8) != before
    assert sources.source_fingerprint("bic", count=4, rank=8) != before
