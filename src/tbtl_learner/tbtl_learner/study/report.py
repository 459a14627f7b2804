"""The study's report: each paper claim next to our measurement, with intervals, tests and verdicts.

``write_report(folder)`` reads what ``python -m tbtl_learner.study`` wrote into ``folder``
(transfer.json, competitors/, ours/, keep_in/, sweep/, curriculum.json, arm.json, contextual.json,
library.json, validation.json) and writes
``REPORT.md`` there, with the pictures of :mod:`tbtl_learner.study.pictures`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tbtl_learner.study.arm import ARM_FILE
from tbtl_learner.study.claims import Claim, TransferEvidence, comparisons, measured_text, transfer_claims
from tbtl_learner.study.contextual import CONTEXTUAL_FILE, HELD_OUT_FIRST
from tbtl_learner.study.curriculum import curriculum_file
from tbtl_learner.study.library import LIBRARY_FILE
from tbtl_learner.study.pictures import (
    arm_pictures,
    bic_trajectory,
    comparison_bars,
    curriculum_curves,
    learning_curves,
    matrix_heatmaps,
)
from tbtl_learner.study.schema import COMPETITORS, LABELS, NAMES, OURS, PAPER_METHODS, cost_text, mean_of, pair_rows
from tbtl_learner.study.statistics import (
    bootstrap_interval,
    lower_significantly,
    pair_units,
    paired_test,
    unit_outcomes,
)
from tbtl_learner.study.transfer import RUNS_FILE, read_journal
from tbtl_sim.core.episode import tick_count
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import EPISODE_DURATION


def competitor_comparison(study: dict) -> dict:
    """Fig. 5a,b's numbers: each method's average total cost over the pairs, the share of pairs where
    Tensor's mean total cost is lower than each competitor's, and the pairs where it is significantly lower."""
    families = study["families"]
    pairs = [(s, t) for s in families for t in families]
    methods = [m for m in ("tensor", *COMPETITORS) if m in study["methods"]]
    average = {m: float(np.nanmean([mean_of(pair_rows(study, s, t, m), "total_cost") for s, t in pairs]))
               for m in methods}
    wins, significant, compared = {}, {}, {}
    for m in methods[1:]:
        ran = [(s, t) for s, t in pairs if pair_rows(study, s, t, m)]  # all 16 unless the study is partial
        won = [mean_of(pair_rows(study, s, t, "tensor"), "total_cost") < mean_of(pair_rows(study, s, t, m), "total_cost")
               for s, t in ran]
        wins[m] = float(np.mean(won)) if won else float("nan")
        significant[m] = sum(lower_significantly(paired_test(pair_units(study, s, t, "tensor"), pair_units(study, s, t, m),
                                                             "cost_per_rollout")) for s, t in ran)
        compared[m] = len(ran)
    return {"average_total_cost": average, "tensor_wins": wins, "tensor_significant_wins": significant,
            "pairs": compared}


def sources_section(transfer: dict) -> list[str]:
    """The sources' refinement (Sec. 3.3), the ranks the rule chose and how far Tensor's start is from Matrix's."""
    info = transfer.get("sources")
    if not info:
        return []
    lines = ["Sources (RBF+PD), refined by constructive MTL and factorised with the rank rule:", "",
             "| family | MTL rollouts | success before -> after | mean cost before -> after | sources improved | "
             "ranks (K1, K2, K) | held-out error at those / at Matrix-equivalent ranks | Tensor's span from "
             "Matrix's |", "|---|---|---|---|---|---|---|---|"]
    for family, i in info.items():
        r = i.get("refinement") or {}
        rule = i.get("rank_rule") or {}
        errors = rule.get("held_out_error", {})
        ranks = i.get("ranks") or []
        chosen = errors.get(f"{ranks[0]},{ranks[1]}") if len(ranks) == 3 else None
        full = errors.get(max(errors, key=lambda k: tuple(int(v) for v in k.split(",")))) if errors else None
        lines.append(
            f"| {NAMES[family]} | {r.get('rollouts', '-')} | {r.get('imitation_success', float('nan')):.0%} -> "
            f"{r.get('refined_success', float('nan')):.0%} | {r.get('imitation_mean_cost', float('nan')):.1f} -> "
            f"{r.get('refined_mean_cost', float('nan')):.1f} | {r.get('improved_sources', '-')} | {tuple(ranks)} | "
            + (f"{chosen:.3f} / {full:.3f}" if chosen is not None and full is not None else "-")
            + f" | {i.get('span_angle_to_matrix_deg', float('nan')):.1f} deg |")
    refined = [(f, p, r) for f, i in info.items() for p, r in (i.get("clone_refinement") or {}).items()]
    if refined:
        lines += ["", "Competitor sources, refined by RL in their own class (goal: within 10 points of RBF+PD):", "",
                  "| family | class | rollouts | rounds x rollouts per source | success clone -> refined | goal | "
                  "mean cost clone -> refined | cap hit |", "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {NAMES[f]} | {LABELS.get(p, p)} | {r['rollouts']} | {r['rounds']} x {r['round_budget']} (cap "
                  f"{r['cap']}) | {r['clone_success']:.0%} -> "
                  f"{r['refined_success']:.0%} | {r['target_success']:.0%} | {r['clone_mean_cost']:.1f} -> "
                  f"{r['refined_mean_cost']:.1f} | {'yes' if r['cap_hit'] else 'no'} |" for f, p, r in refined]
    lines += ["", "Held-out error: RMS residual, in search units, of each source fitted by the best s from the "
              "latent skills of the other sources. The span angle is the largest principal angle between the "
              "spans of Tensor's and Matrix's initial bases (0: Tensor starts where Matrix does).", ""]
    return lines


def _ci_text(values, percent: bool) -> str:
    mean, low, high = bootstrap_interval(values)
    if not np.isfinite(mean):
        return "n/a"
    if percent:
        return f"{mean:.0%} [{low:.0%}, {high:.0%}]"
    return f"{mean:.1f} [{low:.1f}, {high:.1f}]"


def _p_text(test: dict) -> str:
    if not np.isfinite(test["p"]):
        return "n/a"
    sign = "<" if test["mean_difference"] < 0 else (">" if test["mean_difference"] > 0 else "=")
    return f"{sign} p={test['p']:.2g}"


TUNING_SEEDS = {0, 1, 7, 8, 9, 10, 11}  # the seeds the tuning records ran (results/tuning)
CLAIMS_FILE = "claims.json"  # the transfer section's claims as data (study.claims.Claim)


def transfer_section(transfer: dict, methods: list[str], ours: list[str], folder: Path | None = None) -> list[str]:
    """Sec. 4.2 with intervals and tests: per pair and method, success, in-cup-at-end, mean cost per rollout
    and the area under the success curve (95% bootstrap intervals over (seed, target) units); the orderings
    by paired Wilcoxon tests on mean cost per rollout; the claims (:mod:`tbtl_learner.study.claims`)."""
    evidence = TransferEvidence(transfer, methods + ours)
    claims = transfer_claims(evidence, ours)
    if folder is not None:
        (folder / CLAIMS_FILE).write_text(json.dumps([c.as_dict() for c in claims], indent=1) + "\n")
    lines = metric_tables(evidence) + paired_tests_table(evidence, ours) + claims_table(claims)
    lines += guard_note(transfer, evidence)
    if transfer.get("ours_partial"):
        lines += ["", f"**{LABELS['shaped']} is partial: {transfer['ours_partial']}; its counts are over the units "
                  "it has.**"]
    lines += catch_table(evidence)
    return lines + keep_in_section(folder, transfer) if folder is not None else lines


def metric_tables(e: TransferEvidence) -> list[str]:
    n_units = max((len(u) for u in e.units.values()), default=0)
    lines = ["", "## 1. Transfer matrix (Sec. 4.2, Fig. 4)", "",
             f"Each cell: mean over the {n_units} (seed, target) units with its 95% bootstrap interval. "
             "Success is the paper's criterion (ball within the cup's inner radius when it descends through the "
             "rim height, t_m); *in cup at end* is the ball inside the cup when the episode ends; cost is the "
             "mean J per rollout of each target's rollouts (every method spends exactly the budget); AUC is the "
             "area under the success curve over the budget (0..1).", ""]
    for metric, title, percent in (("success", "success at the end (t_m criterion)", True),
                                   ("in_cup", "ball in the cup at the end of the episode", True),
                                   ("cost_per_rollout", "mean cost per rollout (lower is better)", False),
                                   ("auc", "area under the success curve", True)):
        rows = [(s, t) for s, t in e.pairs if t != "reach"] if metric == "in_cup" else e.pairs
        lines += [f"### {title}", "", "| source -> target | " + " | ".join(LABELS[m] for m in e.methods) + " |",
                  "|---|" + "---|" * len(e.methods)]
        for s, t in rows:
            cells = [_ci_text([u[metric] for u in e.units[(s, t, m)].values()], percent) for m in e.methods]
            lines.append(f"| {NAMES[s]} -> {NAMES[t]} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def paired_tests_table(e: TransferEvidence, ours: list[str]) -> list[str]:
    tested = comparisons(e.methods, ours)
    lines = ["### Paired tests on mean cost per rollout", "",
             "Two-sided Wilcoxon signed-rank over the paired (seed, target) units; `<` means the first method's "
             "cost is lower (better). Uncorrected p per cell; the counts below also give Holm's correction over "
             "the 16 pairs.", "",
             "| source -> target | " + " | ".join(f"{LABELS[a]} vs {LABELS[b]}" for a, b in tested) + " |",
             "|---|" + "---|" * len(tested)]
    for s, t in e.pairs:
        lines.append(f"| {NAMES[s]} -> {NAMES[t]} | " + " | ".join(_p_text(e.test(s, t, a, b)) for a, b in tested)
                     + " |")
    return lines


def claims_table(claims: list[Claim]) -> list[str]:
    lines = ["", "| paper claim / our goal | measured (of 16 pairs; Holm-corrected in brackets) | verdict |",
             "|---|---|---|"]
    for c in claims:
        shown = "**does not hold**" if c.verdict == "does not hold" else c.verdict
        lines.append(f"| {c.claim} | {measured_text(c)} | {shown} |")
    return lines


def guard_note(transfer: dict, e: TransferEvidence) -> list[str]:
    """Where Shaped's guard took the default policy, per pair."""
    guarded: dict[tuple, int] = {}
    for r in transfer["runs"]:
        if r["method"] == "shaped":
            guarded[(r["source"], r["target"])] = guarded.get((r["source"], r["target"]), 0) + sum(
                r.get("from_default", []))
    if not any(guarded.values()):
        return []
    return ["", f"{LABELS['shaped']}'s guard against negative transfer (the default policy joins the pick; a target "
            "on which it does the task better than every source is searched from it) took the default on: "
            + ", ".join(f"{NAMES[s]} -> {NAMES[t]} {n} of {len(e.units[(s, t, 'shaped')])} units"
                        for (s, t), n in guarded.items() if n) + "."]


def catch_table(e: TransferEvidence) -> list[str]:
    if not any(t in ("bic", "cast") for _, t in e.pairs):
        return []
    lines = ["", "Catches that mean it: over the BIC and casting targets, the paper's t_m criterion against "
             "the ball in the cup at the end (mean over pairs and units):", "",
             "| method | BIC t_m success | BIC in cup at end | Cast t_m success | Cast in cup at end |",
             "|---|---|---|---|---|"]
    for m in e.methods:
        cells = []
        for t in ("bic", "cast"):
            us = [u for s in e.families for u in e.units.get((s, t, m), {}).values()]
            cells += [f"{np.mean([u['success'] for u in us]):.0%}" if us else "-",
                      f"{np.mean([u['in_cup'] for u in us]):.0%}" if us else "-"]
        lines.append(f"| {LABELS[m]} | " + " | ".join(cells) + " |")
    return lines


def sweep_section(folder: Path, transfer: dict) -> list[str]:
    """The budget sweep: per pair and budget, each method's success and mean cost per rollout, and the
    method with the lowest cost with its paired test against the runner-up (the study's own budget is
    read from the study, restricted to the sweep's seeds)."""
    studies = {}
    for path in sorted((folder / "sweep").glob("budget_*/transfer.json")):
        study = json.loads(path.read_text())
        studies[study["scale"]["budget"]] = study
    if not studies:
        return []
    seeds = set(next(iter(studies.values()))["scale"]["seeds"])
    main = {**transfer, "runs": [r for r in transfer["runs"] if r["seed"] in seeds]}
    studies.setdefault(transfer["scale"]["budget"], main)
    methods = [m for m in PAPER_METHODS if all(m in st["methods"] for st in studies.values())]
    pairs = [tuple(p) for p in next(iter(s for b, s in studies.items() if "pairs" in s))["pairs"]]
    lines = ["", "## Budget sweep", "",
             f"The paper's methods on {len(pairs)} pairs at {len(studies)} budgets (seeds {sorted(seeds)}, "
             f"{len(seeds)} x {transfer['scale']['targets']} units per cell; the study's own budget restricted to "
             "these seeds). Cell: success at the end / mean cost per rollout. *Lowest*: the method with the "
             "lowest mean cost, and the Wilcoxon p against the runner-up.", "",
             "| pair | budget | " + " | ".join(LABELS[m] for m in methods) + " | lowest cost |",
             "|---|---|" + "---|" * (len(methods) + 1)]
    for s, t in pairs:
        for budget in sorted(studies):
            study = studies[budget]
            units = {m: pair_units(study, s, t, m) for m in methods}
            means = {m: float(np.nanmean([u["cost_per_rollout"] for u in units[m].values()] or [np.nan]))
                     for m in methods}
            cells = [f"{np.mean([u['success'] for u in units[m].values()] or [np.nan]):.0%} / {means[m]:.1f}"
                     for m in methods]
            ranked = sorted(methods, key=lambda m: means[m] if np.isfinite(means[m]) else np.inf)
            test = paired_test(units[ranked[0]], units[ranked[1]], "cost_per_rollout")
            lines.append(f"| {NAMES[s]} -> {NAMES[t]} | {budget} | " + " | ".join(cells)
                         + f" | {LABELS[ranked[0]]} (p={test['p']:.2g} vs {LABELS[ranked[1]]}) |")
    return lines


KEEP_IN_FOLDER = "keep_in"


def keep_in_section(folder: Path, transfer: dict) -> list[str]:
    """Ours against the paper's cost on the catching targets: Tensor-keep (the catch term again at the
    episode's end) against Tensor (the study's runs) on the same pairs, seeds and targets."""
    path = folder / KEEP_IN_FOLDER / "transfer.json"
    if not path.exists() or "tensor" not in transfer["methods"]:
        return []
    keep = json.loads(path.read_text())
    pairs = [tuple(p) for p in keep.get("pairs", [])]
    lines = ["", "### Keeping the ball in (ours)", "",
             "Tensor-keep adds `min(b1 d_end^2 - b, 0)` to the fitness, d_end the ball's distance from the cup's "
             "inner centre when the episode ends (the catch term once more, at the end); its reported costs are "
             "the paper's J. Against Tensor on the same units; p: paired Wilcoxon.", "",
             "| pair | Tensor t_m success | Tensor-keep t_m success | Tensor in cup at end | Tensor-keep in cup "
             "at end (p) | Tensor cost/rollout | Tensor-keep cost/rollout (p) |", "|---|---|---|---|---|---|---|"]
    pooled = {"tensor": [], "tensor_keep": []}
    for s, t in pairs:
        a, b = pair_units(transfer, s, t, "tensor"), pair_units(keep, s, t, "tensor_keep")
        common = sorted(set(a) & set(b))
        if not common:
            continue
        a, b = {k: a[k] for k in common}, {k: b[k] for k in common}
        pooled["tensor"] += a.values()
        pooled["tensor_keep"] += b.values()
        cup, cost = paired_test(b, a, "in_cup"), paired_test(b, a, "cost_per_rollout")
        lines.append(f"| {NAMES[s]} -> {NAMES[t]} | {_ci_text([u['success'] for u in a.values()], True)} | "
                     f"{_ci_text([u['success'] for u in b.values()], True)} | "
                     f"{_ci_text([u['in_cup'] for u in a.values()], True)} | "
                     f"{_ci_text([u['in_cup'] for u in b.values()], True)} ({_p_text(cup)}) | "
                     f"{_ci_text([u['cost_per_rollout'] for u in a.values()], False)} | "
                     f"{_ci_text([u['cost_per_rollout'] for u in b.values()], False)} ({_p_text(cost)}) |")
    if pooled["tensor"]:
        a = {i: u for i, u in enumerate(pooled["tensor"])}
        b = {i: u for i, u in enumerate(pooled["tensor_keep"])}
        lines += ["", f"Pooled over the {len(a)} units: in cup at end Tensor "
                  f"{_ci_text([u['in_cup'] for u in a.values()], True)}, Tensor-keep "
                  f"{_ci_text([u['in_cup'] for u in b.values()], True)} ({_p_text(paired_test(b, a, 'in_cup'))}); "
                  f"t_m success Tensor {_ci_text([u['success'] for u in a.values()], True)}, Tensor-keep "
                  f"{_ci_text([u['success'] for u in b.values()], True)} "
                  f"({_p_text(paired_test(b, a, 'success'))})."]
    return lines


COMPETITORS_FOLDER = "competitors"
OURS_FOLDER = "ours"  # transfer --methods shaped --out <folder>/ours: our method, run apart, merged as the competitors


def merged_studies(main: dict, extra: dict) -> dict:
    """A transfer study with another one's methods added (same scale, seeds and targets, run apart:
    e.g. ``transfer --methods ella rbf_ella fcnn --out <folder>/competitors``)."""
    if extra["scale"]["seeds"] != main["scale"]["seeds"] or extra["scale"]["budget"] != main["scale"]["budget"]:
        raise ValueError("the studies to merge differ in seeds or budget")
    new = [m for m in extra["methods"] if m not in main["methods"]]
    success = {f: {**main["source_success"].get(f, {}), **extra["source_success"].get(f, {})}
               for f in main["families"]}
    info = {f: {**i, "clone_refinement": {**(i.get("clone_refinement") or {}),
                                          **((extra.get("sources") or {}).get(f, {}).get("clone_refinement") or {})}}
            for f, i in (main.get("sources") or {}).items()}
    return {**main, "methods": main["methods"] + new, "source_success": success, "sources": info,
            "runs": main["runs"] + [r for r in extra["runs"] if r["method"] in new],
            "wall_s": main["wall_s"] + extra["wall_s"]}


def journal_study(folder: Path, like: dict) -> dict | None:
    """A study still running (or stopped) read from its journal of finished runs: ``like``'s scale and
    families, the methods the journal holds, and ``partial`` saying how many runs it has."""
    path = folder / RUNS_FILE
    if not path.exists():
        return None
    _, rows = read_journal(path)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    return {**like, "methods": methods, "runs": rows, "source_success": {}, "wall_s": sum(r["wall_s"] for r in rows),
            "partial": f"{len(rows)} finished runs read from its journal (the study did not finish)"}


def arm_section(folder: Path, pictures: list) -> list[str]:
    """The learned policies on the 7-joint arm against the ideal end-effector, and fine-tuning on it."""
    path = folder / ARM_FILE
    if not path.exists():
        return []
    arm = json.loads(path.read_text())
    lines = ["", "## On a 7-joint arm", "",
             f"The study's RBF+PD sources of every family (imitation fits refined by constructive MTL, on their own "
             f"source tasks), learned on the ideal end-effector, unchanged, on the {arm['arm']} (the task-space "
             "controller of `tbtl_control`, as on a real arm: damped least squares on the flange's Jacobian, holding "
             "the task plane and the flange's orientation, within the joint limits of the arm's specification, "
             "75-135 deg/s) against the ideal end-effector. Tracking: the flange's 3-D distance from the commanded "
             "motion, RMS over an episode (median and max over the policies). Limited: the share of control ticks at "
             "which a joint's velocity limit scaled the motion down / a joint was held at a position limit. Near a "
             "limit: joints that came within 5% of their range of a position limit. `python -m tbtl_learner.study "
             "arm`.", "",
             "| family | policies | success ideal | success on the arm | in cup at the end (arm) | tracking RMS "
             "median / max | tracked within 1 cm RMS | orientation error max | velocity-limited ticks | "
             "position-limited ticks | joints near a limit |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    ticks = tick_count(EPISODE_DURATION, PhysicsConfig().control_period)  # the arm study runs the default world
    for family, f in arm["families"].items():
        rows = f["policies"]
        lower, upper = np.array(f["joint_lower"]), np.array(f["joint_upper"])
        margin = 0.05 * (upper - lower)
        near = sorted({j + 1 for r in rows for j in range(len(lower))
                       if r["joint_min"][j] < lower[j] + margin[j] or r["joint_max"][j] > upper[j] - margin[j]})
        catch = f"{np.mean([r['in_cup_at_end'] for r in rows]):.0%}" if family in ("bic", "cast") else "-"
        lines.append(
            f"| {NAMES[family]} | {len(rows)} | {np.mean([r['ideal_success'] for r in rows]):.0%} | "
            f"{np.mean([r['success'] for r in rows]):.0%} | {catch} | "
            f"{1e3 * np.median([r['tracking_rms'] for r in rows]):.1f} / "
            f"{1e3 * np.max([r['tracking_rms'] for r in rows]):.1f} mm | "
            f"{sum(r['tracking_rms'] < 0.01 for r in rows)} of {len(rows)} | "
            f"{np.degrees(np.max([r['orientation_error_max'] for r in rows])):.1f} deg | "
            f"{np.mean([r['velocity_limited_ticks'] for r in rows]) / ticks:.0%} | "
            f"{np.mean([r['position_limited_ticks'] for r in rows]) / ticks:.0%} | "
            f"{', '.join(f'A{j}' for j in near) or 'none'} |")
    lines += arm_learning_table(arm)
    lines += ["", "Goals: tracking below 1 cm RMS on reach; >= 80% of the learned throw and reach policies succeed "
              "unchanged; learning on the arm reaches 90% on reach and ball-in-cup within 2,000 rollouts."]
    picture = arm_pictures(arm, folder / "fig6_arm_bic_catch.png")
    if picture is not None:
        pictures.append(picture)
    return lines


def arm_learning_table(arm: dict) -> list[str]:
    """Learning on the arm: CMA-ES from each failing policy and, where the study ran it, ours."""
    ours = arm.get("ours", {})
    lines = ["", "Learning on the arm: the policies learned on the ideal end-effector transferred to the arm, and each "
              "that fails there refined by CMA-ES from itself (direct, sigma0 row-scale units), within the budget per "
              "family; rollouts counted from the first check of every policy."
              + (f" Ours, on the same budget: Shaped's W search over the family's tasks from the same policies, a "
                 f"policy that succeeds on the arm tried once on each task still failing (Shaped v2's options but "
                 f"{arm['ours_options']}; chosen before the first run, not tuned on the arm); 90% read at generation "
                 "ends, as for CMA-ES. One run of each per family (seed 0): single measurements, without an interval "
                 "or a test." if ours else ""), "",
              "| family | refined | success at transfer | success after | rollouts | 90% reached after |"
              + (" ours: success after | ours: 90% reached after |" if ours else ""),
              "|---|---|---|---|---|---|" + ("---|---|" if ours else "")]

    def reached(t: dict) -> str:
        return f"{t['first_90_at']} rollouts" if t["first_90_at"] is not None else "not within the budget"

    for family, t in arm["fine_tune"].items():
        lines.append(f"| {NAMES[family]} | {t['refined']} of {len(arm['families'][family]['policies'])} (sigma0 "
                     f"{t['sigma_w']:g}) | {t['start_success']:.0%} | {t['success']:.0%} | {t['rollouts']} | "
                     f"{reached(t)} |" + (f" {ours[family]['success']:.0%} | {reached(ours[family])} |" if ours else ""))
    return lines


def library_section(folder: Path, transfer: dict) -> list[str]:
    """The lifelong library's growth, and leave-one-family-out transfer against the best single source family."""
    path = folder / LIBRARY_FILE
    if not path.exists():
        return []
    study = json.loads(path.read_text())
    method, budget = study["method"], study["scale"]["budget"]
    lines = ["", "## Lifelong latent-skill library (ours)", "",
             "One library over the study's sources of every family (16 refined policies each), grown one family at a "
             "time (`core/library.py`; `python -m tbtl_learner.study library`). Each version's Tucker factorisation "
             "starts HOOI from the previous version's factors (warm start) and is rotated back towards them; the "
             "same growth from HOSVD each time is run beside it. Fit: relative error in search units.", "",
             "| version | added | tasks | ranks (K1, K2, K) | fit (warm start) | HOOI iterations warm / HOSVD | "
             "fit from HOSVD |", "|---|---|---|---|---|---|---|"]
    for g in study["growth"]:
        lines.append(f"| {g['version']} | {', '.join(NAMES[f] for f in g['families_added'])} | {g['tasks']} | "
                     f"{tuple(g['ranks'])} | {g['fit_error']:.4f} | {g['hooi_iterations']} / {g['hosvd_iterations']} | "
                     f"{g['hosvd_fit_error']:.4f} |")
    lines += ["", f"Leave one family out: {LABELS[method]} on each family's targets (the transfer study's seeds, "
              f"targets and budget of {budget}) from the library of the other three families (48 tasks), against "
              f"the same method from each single other family in the transfer study; *best single* is the one with "
              "the lowest mean cost per rollout, picked on these very units (which favours it). Cells: mean over "
              "(seed, target) units with 95% bootstrap intervals; test: Wilcoxon signed-rank on cost per rollout, "
              "library minus best single.", "",
              "| target | library: success | library: cost per rollout | best single source | its success | "
              "its cost per rollout | library - best single | success after the pick (zero-shot start): library / "
              "best single | success at half the budget: library / best single |",
              "|---|---|---|---|---|---|---|---|---|"]

    for target in transfer["families"]:
        row = library_row(target, study, transfer)
        if row:
            lines.append(row)
    return lines


def success_at(rows: list[dict], rollouts: int | None) -> str:
    """Mean over runs of the incumbents' success after the pick (None; the first generation in a row from before
    ``pick_rollouts`` was kept, when no pick was raced) or at ``rollouts``."""
    values = []
    for r in rows:
        until = r.get("pick_rollouts", r["curve"][0][0]) if rollouts is None else rollouts
        curve = [c for c in r["curve"] if c[0] <= until]
        values.append(curve[-1][2] if curve else 0.0)
    return f"{np.mean(values):.0%}" if values else "-"


def library_row(target: str, study: dict, transfer: dict) -> str | None:
    """One target family's row: the library against the best single source family (None without library runs)."""
    method, budget = study["method"], study["scale"]["budget"]
    library_units = {u["key"]: u for r in study["runs"] if r["target"] == target for u in unit_outcomes(r, budget)}
    singles = {s: pair_units(transfer, s, target, method) for s in transfer["families"] if s != target}
    singles = {s: u for s, u in singles.items() if u}
    if not library_units:
        return None
    cells = [_ci_text([u["success"] for u in library_units.values()], True),
             _ci_text([u["cost_per_rollout"] for u in library_units.values()], False)]
    library_rows = [r for r in study["runs"] if r["target"] == target]
    if singles:
        best = min(singles, key=lambda s: np.mean([u["cost_per_rollout"] for u in singles[s].values()]))
        test = paired_test(library_units, singles[best], "cost_per_rollout")
        single_rows = pair_rows(transfer, best, target, method)
        cells += [NAMES[best], _ci_text([u["success"] for u in singles[best].values()], True),
                  _ci_text([u["cost_per_rollout"] for u in singles[best].values()], False),
                  f"{test['mean_difference']:+.1f} ({_p_text(test)}, n={test['n']})",
                  f"{success_at(library_rows, None)} / {success_at(single_rows, None)}",
                  f"{success_at(library_rows, budget // 2)} / {success_at(single_rows, budget // 2)}"]
    else:
        cells += ["(no single-family runs of this method)", "-", "-", "-", success_at(library_rows, None),
                  success_at(library_rows, budget // 2)]
    return f"| {NAMES[target]} | " + " | ".join(cells) + " |"


def _fine_tune_starts(study: dict) -> str:
    """How the contextual study's fine-tuning started (its starts per task; 1 in files that do not say)."""
    count = study.get("fine_tune_starts", 1)
    if count == 1:
        return "W(c) (its first generation is the zero-shot rollouts)"
    return (f"{count} starts per task: W(c) first (its first generation is the zero-shot rollouts), then, while a task "
            "fails, one rollout per round of the next of the policies of the nearest learned tasks (both policy sets "
            "in turn, `ContextualWeights.starts_for`), the W search from each task's best start")


def median_all(runs: list[dict], by_rollout: bool) -> float:
    """The median over every group, a group that never reaches 90% counted as never (infinite)."""
    values = [r["first_90_at_rollout" if by_rollout else "first_90_at"] for r in runs]
    return float(np.median([np.inf if v is None else v for v in values]))


def ratio_text(ours: float, tensor: float) -> str:
    if not np.isfinite(ours):
        return "- (ours not reached in most groups)"
    ratio = ours / tensor
    return f"{ratio:.3f} ({ours:g} / {tensor:g}): {'met' if ratio <= 0.25 else 'not met'}"


def reached(runs: list[dict], by_rollout: bool) -> str:
    values = [r["first_90_at_rollout" if by_rollout else "first_90_at"] for r in runs]
    hit = sorted(v for v in values if v is not None)
    median = f"median {np.median(hit):g}" if hit else "none"
    each = ", ".join("not reached" if v is None else (f"{v} ({r['first_90_at']})" if by_rollout else str(v))
                     for v, r in zip(values, runs))
    return f"{len(hit)} of {len(values)} groups reach it ({median}; each: {each})"


def loo_text(candidates: dict) -> str:
    return " / ".join(f"{candidates[r]['loo_success']:.0%}" if r in candidates else "-"
                      for r in ("nearest", "linear", "kernel"))


def contextual_section(folder: Path) -> list[str]:
    """Contextual task weights: zero-shot success on held-out variants, then fine-tuning against Tensor."""
    path = folder / CONTEXTUAL_FILE
    if not path.exists():
        return []
    study = json.loads(path.read_text())
    budget = study["budget"]
    families = study["families"]
    n = len(next(iter(families.values()))["held_out"])
    # counted by rollout where the file has it, else only at generation ends
    by_rollout = all("first_90_at_rollout" in g[m] for f in families.values() for g in f["groups"]
                     for m in ("contextual", "tensor"))
    counted = ("counted by rollout (a generation's rollouts taken in turn over the tasks) and, in brackets, at "
               "generation ends (a W-search generation is 16 rollouts per task, Tensor's 10 or 22)" if by_rollout
               else "counted at generation ends")
    lines = ["", "## Contextual task weights (ours)", "",
             "W(c), a regression of each family's learned policies (its 16 sources, as imitation policies and as "
             "refined by RL) on their task parameters (`core/contextual.py`): nearest task, ridge-linear, or "
             "Gaussian-kernel ridge on either set, chosen by leave-one-out success on the sources themselves (each "
             "source's policy predicted from the other 15 and rolled out; ties: lower mean cost). "
             f"Zero-shot: W(c) of {n} held-out target variants per family (variants {HELD_OUT_FIRST}-"
             f"{HELD_OUT_FIRST + n - 1}: not the transfer study's variants 8-27 nor the fine-tuning's tuning variants 0-27, but "
             "the transfer tuning records' seeds 7-11 ran on variants 28-47) rolled out once. Fine-tuning: groups of "
             f"{study['scale']['targets']} of them, {budget} rollouts each, {LABELS[study['fine_tune']]}'s W search "
             f"(no Tensor stage) from {_fine_tune_starts(study)} against Tensor "
             f"(Algorithm 1, s from a random source of the family); rollouts until 90% of a group's tasks succeed, "
             f"{counted}. Fine-tuning options: {study.get('fine_tune_options', {})}. `python -m tbtl_learner.study "
             "contextual`.", "",
             "| family | policies and regression chosen | leave-one-out success of nearest / linear / kernel, by "
             "policy set | zero-shot success | zero-shot mean cost | rollouts to 90%: fine-tuned from W(c) | rollouts to "
             "90%: Tensor | ours / Tensor (medians of all groups; goal <= 0.25) |",
             "|---|---|---|---|---|---|---|---|"]

    for family, f in families.items():
        sets = f["selection"].get("sets") or {"refined": f["selection"]["candidates"]}  # before policy sets: refined
        loo = "; ".join(f"{name} {loo_text(candidates)}" for name, candidates in sets.items())
        chosen = f"{f.get('policy_set', 'refined')}, {f['regression']}"
        lines.append(f"| {NAMES[family]} | {chosen} | {loo} | "
                     f"{_ci_text([z['success'] for z in f['zero_shot']], True)} | "
                     f"{cost_text(np.mean([z['cost'] for z in f['zero_shot']]))} | "
                     f"{reached([g['contextual'] for g in f['groups']], by_rollout)} | "
                     f"{reached([g['tensor'] for g in f['groups']], by_rollout)} | "
                     f"{ratio_text(*(median_all([g[m] for g in f['groups']], by_rollout) for m in ('contextual', 'tensor')))} |")
    lines += ["", "Goals: zero-shot >= 80% on reach and throw and >= 50% on BIC and casting; fine-tuning from W(c) "
              "reaches 90% in at most a quarter of Tensor's rollouts."]
    return lines


def curriculum_ours_section(folder: Path, curriculum: dict | None) -> list[str]:
    """The curriculum with ours transferring stage to stage, next to the paper's (Tensor) and no curriculum."""
    path = folder / curriculum_file("shaped")
    if not path.exists():
        return []
    ours = json.loads(path.read_text())
    paper = {r["seed"]: r for r in (curriculum or {}).get("runs", [])}
    runs = ours["runs"]
    lines = ["", f"### Curriculum with {LABELS['shaped']}", "",
             f"The same curriculum (Reach -> Throw, {runs[0]['pretrain']} pretraining trials, then {runs[0]['budget']} "
             f"on BIC; {runs[0]['targets']} targets per family; no demonstrations), each stage transferring to the "
             f"next by {LABELS['shaped']} instead of Tensor. `python -m tbtl_learner.study curriculum "
             "--transfer-method shaped`.", "",
             "| seed | CL (ours) BIC success | CL (ours) first >= 90% at trial | CL (Tensor) first >= 90% at trial | "
             "NC first >= 90% at trial |", "|---|---|---|---|---|"]
    for r in runs:
        p = paper.get(r["seed"], {})
        lines.append(f"| {r['seed']} | {r['cl_success']:.0%} | {r['cl_first_90_at'] or 'not reached'} | "
                     f"{p.get('cl_first_90_at') or ('not reached' if p else '-')} | "
                     f"{p.get('nc_first_90_at') or ('not reached' if p else '-')} |")
    within = [r["cl_first_90_at"] for r in runs if r["cl_first_90_at"] is not None]
    total = runs[0]["pretrain"] + runs[0]["budget"]
    lines += ["", f"Goal: BIC >= 90% within {total:,} trials on >= 4 of 5 seeds: {len(within)} of {len(runs)}; "
              f"within 5,000 (stretch): {sum(t <= 5000 for t in within)} of {len(runs)}."]
    return lines


def load_transfer(folder: Path) -> dict:
    """transfer.json with the competitors' and ours' studies merged in (from their journals while partial)."""
    transfer = json.loads((folder / "transfer.json").read_text())
    for name in (COMPETITORS_FOLDER, OURS_FOLDER):
        extra_folder = folder / name
        if (extra_folder / "transfer.json").exists():
            transfer = merged_studies(transfer, json.loads((extra_folder / "transfer.json").read_text()))
            transfer[f"{name}_merged"] = True
        elif (extra := journal_study(extra_folder, transfer)) is not None:
            transfer = {**merged_studies(transfer, extra), f"{name}_partial": extra["partial"]}
    return transfer


def report_pictures(folder: Path, transfer: dict, curves: list[str], comparison: dict | None,
                    curriculum: dict | None) -> list[Path]:
    pictures = [learning_curves(transfer, curves, folder / "fig4a_learning_curves.png"),
                learning_curves(transfer, curves, folder / "fig4a_success_curves.png", 2, "success rate"),
                matrix_heatmaps(transfer, folder / "fig4b_success_and_total_cost.png")]
    if comparison is not None:
        pictures.append(comparison_bars(comparison, folder / "fig5ab_comparison.png"))
        pictures.append(learning_curves(transfer, ["tensor", *[m for m in COMPETITORS if m in transfer["methods"]]],
                                        folder / "fig5a_competitor_curves.png"))
    trajectory = bic_trajectory(transfer, folder / "fig3_bic_tensor_transfer.png")
    if trajectory:
        pictures.insert(0, trajectory)
    if curriculum:
        pictures.append(curriculum_curves(curriculum, folder / "fig5cd_curriculum.png"))
    return pictures


MACHINES_NOTE = (
    "- Machines: Shaped's runs (`ours/`, merged in) were made on an AVX2 machine (AMD EPYC) from sources built there, "
    "every other method's on AVX-512 machines from sources built there. The two builds of the sources differ in their "
    "last bits (numpy's AVX-512 kernels, OpenBLAS's per-CPU kernels), so Shaped's paired tests compare runs from "
    "sources that are not bit-identical; the other methods re-run on the AVX2 machine (`results/replication_avx2`) "
    "move their counts of significant pairs by one or two.")


SHAPED_V1_NOTE = (
    "- Shaped here is **v1**: its option set before the ablation (results/tuning/shaped_ablation_seeds_7_11), made at "
    "commit 443355f and evaluated on these seeds nine times with nine option sets. v2, the core and settle, is "
    "evaluated on draws of its own (\"Evaluations of ours\"); to re-run v1, check out 443355f.")


def setup_section(transfer: dict, curriculum: dict | None) -> list[str]:
    families, scale = transfer["families"], transfer["scale"]
    quick = scale.get("name") == "quick"
    return [
        "# Reproduction report: tensor-based knowledge transfer across skill categories",
        "",
        "Generated by `python -m tbtl_learner.study report` from the JSON results in this folder.",
        "" if not quick else "**This is the `--quick` smoke scale: the numbers say nothing about the method.**",
        "",
        "## Set-up",
        f"- Families: {', '.join(NAMES[f] for f in families)}; {scale['sources']} source variants per family; "
        f"{scale['targets']} target variants per run (seed s learns targets s*{scale['targets']}.."
        f"s*{scale['targets']}+{scale['targets'] - 1} of the family's 50).",
        f"- Budget: {scale['budget']} rollouts per run (all targets together), seeds {list(scale['seeds'])}; "
        "every method the same budget, targets and seeds.",
        ("- The tuning seeds 0, 1 and 7-11 (targets 0-7 and 28-47) tuned the methods (results/tuning) and are held "
         "out; " if not TUNING_SEEDS & set(scale["seeds"]) else "- These seeds include tuning seeds (not held out); ")
        + f"{len(scale['seeds'])} seeds x {scale['targets']} targets = {len(scale['seeds']) * scale['targets']} "
        "(seed, target) units per method and pair, disjoint targets across seeds.",
        "- Sources: RBF+PD = imitation fits of computed demonstrations refined by constructive MTL (Sec. 3.3, "
        f"{scale.get('refine_budget', 0)} rollouts per family), factorised in search units with the rank rule's "
        "ranks (the fewest parameters whose leave-one-source-out error is within 5% of the best candidate's); "
        "ELLA / RBF-ELLA / FCNN = behavioural clones of the imitation fits, refined by RL in their own class "
        "(rounds of CMA-ES on each still-failing source) until within 10 points of RBF+PD's success or a cap of "
        "rollouts per source (their table below).",
        "- Tuning (every record in results/tuning, each on variants the study holds out): Shaped's options on the "
        "tuning seeds 0, 1 and 7-11 (target variants 0-7 and 28-47 of every family), its ablation on 7-11; the "
        "curriculum's on seeds 0, 1, 7 and 8; the contextual fine-tuning's on target variants 0-27 of BIC and casting "
        f"in groups of 4 (the contextual study's held-out variants, {HELD_OUT_FIRST}-47, are those the tuning seeds "
        "7-11 use here: held out from the contextual tuning, not from Shaped's).",
        "- Cost per rollout of a (seed, target) unit: the J summed over that target's rollouts, over their count "
        "(per target, as the paired tests and the cost tables compute it).",
        *([MACHINES_NOTE, SHAPED_V1_NOTE] if transfer.get("ours_merged") else []),
        f"- Wall time: transfer study {transfer['wall_s'] / 60:.1f} min"
        + (f" (its parts summed, competitors included; the runs' own times sum to "
           f"{sum(r['wall_s'] for r in transfer['runs']) / 60:.1f} min)"
           if transfer.get("sources") else "")
        + (f", curriculum {curriculum['wall_s'] / 60:.1f} min" if curriculum else "")
        + f" on {transfer.get('machine', 'an unrecorded machine')}.",
        "- Reproduce: `bash scripts/reproduce.sh` (full) or `bash scripts/reproduce.sh --quick`.",
        "",
    ]


def source_success_table(transfer: dict) -> list[str]:
    families = transfer["families"]
    lines = ["Source policies, success on their own source tasks:", "",
             "| family | " + " | ".join(transfer["source_success"][families[0]]) + " |",
             "|---|" + "---|" * len(transfer["source_success"][families[0]])]
    for f in families:
        lines.append(f"| {NAMES[f]} | " + " | ".join(f"{v:.0%}" for v in transfer["source_success"][f].values()) + " |")
    return lines


def comparison_section(comparison: dict | None, transfer: dict) -> list[str]:
    if not comparison:
        return []
    lines = ["", "## 2. Comparative analysis (Sec. 4.3, Fig. 5a,b)", "",
             "ELLA and RBF-ELLA learn by PG-ELLA on CMA-ES (`core/ella.py`), FCNN by matrix transfer, each "
             "from its own sources (behavioural clones of the RBF+PD imitation fits refined by RL, their success "
             "above), on the same pairs, seeds and targets."
             + (f" **Partial: {transfer['competitors_partial']}; the counts are over the pairs it has.**"
                if transfer.get("competitors_partial") else ""), "",
             "| method | average total cost | Tensor wins (lower mean total cost) | Tensor significantly lower "
             "(Wilcoxon p < 0.05, cost per rollout) |", "|---|---|---|---|"]
    for m, v in comparison["average_total_cost"].items():
        win = comparison["tensor_wins"].get(m)
        sig = comparison["tensor_significant_wins"].get(m)
        compared = comparison["pairs"].get(m)
        lines.append(f"| {LABELS[m]} | {cost_text(v)} | {'-' if win is None else f'{win:.0%} of pairs'} | "
                     f"{'-' if sig is None else f'{sig} of {compared} pairs'} |")
    return lines + ["", "Goal: Tensor wins >= 80% against each: "
                    + ", ".join(f"{LABELS[m]} {v:.0%}" for m, v in comparison["tensor_wins"].items()) + "."]


def curriculum_section(curriculum: dict | None, scale: dict) -> list[str]:
    if not curriculum:
        return []
    runs = curriculum["runs"]
    seeds = sorted(r["seed"] for r in runs)
    older = seeds != sorted(scale["seeds"]) and scale.get("name") != "quick"
    lines = ["", "## 3. Curriculum (Sec. 4.4, Fig. 5c,d)", "",
             *([f"**From an earlier run of the study (seeds {seeds}, not the transfer study's): not re-run with "
                "this code.**", ""] if older else []),
             f"CL: Reach -> Throw ({runs[0]['pretrain']} pretraining trials split evenly, multi-task RL from a "
             f"random latent basis, then tensor transfer), then {runs[0]['budget']} on BIC; NC: "
             f"{runs[0]['pretrain'] + runs[0]['budget']} trials on BIC from a random latent basis; "
             f"{runs[0]['targets']} targets per family; no demonstrations.", "",
             "| seed | CL BIC success | CL first >= 90% at trial | NC BIC success | NC first >= 90% at trial | "
             "BIC total cost, last stage: CL vs NC (same trials) |", "|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['seed']} | {r['cl_success']:.0%} | {r['cl_first_90_at'] or 'not reached'} | "
                     f"{r['nc_success']:.0%} | {r['nc_first_90_at'] or 'not reached'} | "
                     f"{cost_text(r['cl_last_stage_cost'])} vs {cost_text(r['nc_cost_same_trials'])} |")
    reached = sum(r["cl_first_90_at"] is not None for r in runs)
    return lines + ["", f"Goal: CL reaches >= 90% BIC success within the trials: {reached} of {len(runs)} seeds."]


def validation_section(folder: Path) -> list[str]:
    path = folder / "validation.json"
    if not path.exists():
        return []
    v = json.loads(path.read_text())
    return ["", "## Validation over ROS", "",
            f"{v['count']} learned Tensor / Tensor-best / Tensor-wide policies, drawn at random, re-run on "
            f"a sim_node + policy_node pair (lockstep): {v['equal']} of {v['count']} have exactly the in-process cost "
            f"({sum(e['success_ros'] for e in v['episodes'])} succeed over ROS). `python -m "
            "tbtl_learner.study validate`."]


EVALUATIONS_FOLDER = "evaluation"  # beside the study's folder: results/evaluation/<name>/protocol.json
# The evaluations of ours made before the evaluation folders existed, as they were run and reported.
EARLIER_EVALUATIONS = (
    "The study's own seeds 2-6 (target variants 8-27 of the study's draw, generator seed 1): Shaped was evaluated "
    "there nine times, with nine option sets, the last change made right after a miss there; its numbers are the "
    "transfer section's, with per-target units.",
    "A draw kept apart from the project (another generator seed, the same ranges; 5 seeds x 4 targets per family, all "
    "16 pairs, 1,500 rollouts), reported there as: Shaped (its option set of the study) at >= 90% on 16 of 16 pairs "
    "and significantly cheaper than each of Scratch, Direct, Matrix and Tensor on 13 of 16 (per-target units, Holm); "
    "its runs are not in this repository.",
)


def evaluations_section(root: Path) -> list[str]:
    """Every evaluation made of ours: the earlier ones in words, then each folder of ``root`` (its protocol fixed in
    a commit before its first run) with its draw, its version of ours and its run-level result."""
    from tbtl_learner.study.evaluation import PROTOCOL_FILE, RUNS_FILE, Protocol, run_level_tests
    from tbtl_learner.study.transfer import journal_rows

    lines = ["", "## Evaluations of ours", "", "Every evaluation of ours that was made, in order:", ""]
    lines += [f"{i}. {text}" for i, text in enumerate(EARLIER_EVALUATIONS, 1)]
    folders = sorted(p.parent for p in root.glob(f"*/{PROTOCOL_FILE}")) if root.is_dir() else []
    for i, folder in enumerate(folders, len(EARLIER_EVALUATIONS) + 1):
        protocol = Protocol.load(folder)
        journal = folder / RUNS_FILE
        rows = journal_rows(journal.read_text().splitlines()) if journal.exists() else []
        expected = len(protocol.runs())
        text = (f"{i}. [{protocol.name}]({Path('..') / EVALUATIONS_FOLDER / folder.name / 'EVALUATION.md'}): generator "
                f"seed {protocol.generator_seed}, seeds {protocol.seeds[0]}-{protocol.seeds[-1]} x {protocol.targets} "
                f"targets per family, {len(protocol.pairs)} pairs, {protocol.budget} rollouts per run; ours: "
                f"`{protocol.ours}` as frozen in its PROTOCOL.md. {len(rows)} of {expected} runs.")
        if rows:
            table = run_level_tests(protocol, rows)
            at_90 = sum(entry["success"][0] >= 0.9 - 1e-9 for entry in table)
            cheaper = sum(all(entry["versus"][o]["holm_rejects"] for o in protocol.versus) for entry in table)
            text += (f" Run level (paired by seed, one-sided Wilcoxon, Holm over the pairs per method): ours at >= 90% "
                     f"on {at_90} of {len(table)} pairs; significantly cheaper than every one of "
                     f"{', '.join(protocol.versus)} on {cheaper} of {len(table)}; " + ", ".join(
                         f"than {o} on {sum(e['versus'][o]['holm_rejects'] for e in table)}" for o in protocol.versus)
                     + (" (partial: the runs so far)." if len(rows) < expected else "."))
        lines.append(text)
    return lines


def write_report(folder: str | Path) -> Path:
    """REPORT.md, claims.json and the pictures from ``folder``'s transfer.json (with ``competitors/`` and
    ``ours/`` merged in when they exist), curriculum.json, keep_in/, sweep/, the arm, contextual and library
    studies and validation.json."""
    folder = Path(folder)
    transfer = load_transfer(folder)
    curriculum_path = folder / "curriculum.json"
    curriculum = json.loads(curriculum_path.read_text()) if curriculum_path.exists() else None
    methods = [m for m in PAPER_METHODS if m in transfer["methods"]]
    ours = [m for m in OURS if m in transfer["methods"]]
    comparison = None
    if any(m in transfer["methods"] for m in COMPETITORS) and "tensor" in transfer["methods"]:
        comparison = competitor_comparison(transfer)
    pictures = report_pictures(folder, transfer, methods + ours, comparison, curriculum)
    lines = setup_section(transfer, curriculum) + sources_section(transfer) + source_success_table(transfer)
    lines += transfer_section(transfer, methods, ours, folder)
    lines += evaluations_section(folder.parent / EVALUATIONS_FOLDER)
    lines += sweep_section(folder, transfer)
    lines += comparison_section(comparison, transfer)
    lines += curriculum_section(curriculum, transfer["scale"])
    lines += curriculum_ours_section(folder, curriculum)
    lines += arm_section(folder, pictures)
    lines += contextual_section(folder)
    lines += library_section(folder, transfer)
    lines += validation_section(folder)
    lines += ["", "## Pictures", ""] + [f"- [{p.name}]({p.name})" for p in pictures] + [""]
    path = folder / "REPORT.md"
    path.write_text("\n".join(lines))
    return path
