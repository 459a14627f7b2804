"""The transfer study (paper Secs. 4.2 and 4.3): every (source, target) family pair with every method.

Sources: the source family's first ``Scale.sources`` variants. RBF+PD sources are imitation fits
of computed demonstrations refined by constructive MTL (Sec. 3.3; ``Scale.refine_budget``
rollouts per family), factorised with the rank rule's ranks; competitor sources are behavioural
clones of the imitation fits (:mod:`tbtl_learner.core.sources`); all cached under ``cache``.
Seed s learns the target variants ``s*T .. s*T+T-1`` of the family's 50, so seeds also sample
different targets. Every method spends exactly the same rollout budget on the same targets with the
same seeds; Scratch does not depend on the source, so it is run once per target family and seed.

Each finished run is appended to ``transfer.runs.jsonl`` at once: a study killed part-way resumes
where it stopped (same scale, methods and sources; otherwise it starts afresh and says so). At the
end it writes ``transfer.json`` (every run, with per-target results and learning curves) and
``transfer.csv`` (one row per pair and method).
"""

from __future__ import annotations

import csv
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import Evaluator
from tbtl_learner.core.latent_skills import LatentSkills, span_angle_to_matrix
from tbtl_learner.core.methods import LearnResult, needs_sources
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.sources import (
    cloned_sources,
    imitation_sources,
    refined_clones,
    refined_sources,
    source_success,
)
from tbtl_learner.study.schema import (
    METHODS,
    TRANSFER_METHODS,
    Scale,
    StudyProgress,
    machine_description,
    pair_rows,
    seed_targets,
    timed_learn,
    whole_runs,
)
from tbtl_sim.core.families import FAMILIES

RUNS_FILE = "transfer.runs.jsonl"
CLONE_SUCCESS_GAP = 0.10  # competitor sources are refined until within 10 points of RBF+PD's success


def run_row(source: str, target: str, label: str, seed: int, targets: int, result: LearnResult, wall: float) -> dict:
    method, policy, _ = METHODS[label]
    return {
        "source": source, "target": target, "method": label, "learner": method, "policy": policy, "seed": seed,
        "targets": targets, "rollouts": result.rollouts_used, "success_rate": result.success_rate,
        "total_cost": result.total_cost, "final_costs": result.costs.tolist(), "wall_s": wall,
        "final_success": result.success.tolist(), "final_in_cup": result.in_cup_at_end.tolist(),
        "task_total_cost": result.task_total_cost.tolist(), "task_rollouts": result.task_rollouts.tolist(),
        "failed_rollouts": result.failed_rollouts,
        **({"from_default": result.from_default.tolist()}
           if result.from_default is not None and result.from_default.any() else {}),
        "curve": [(p.rollouts_used, p.mean_cost, p.success_rate) for p in result.history],
        # the rollouts when the pick of the best sources ended (a raced pick takes two generations)
        **({"pick_rollouts": max(p.rollouts_used for p in result.history if p.phase == "pick")}
           if any(p.phase == "pick" for p in result.history) else {}),
        "task_success_curve": [(p.rollouts_used, [bool(v) for v in p.task_success]) for p in result.history],
        **({"weights": np.round(result.weights, 6).tolist()} if label.startswith("tensor") else {}),
    }


def _run_key(row: dict) -> tuple:
    return (row["source"], row["target"], row["method"], row["seed"])


def journal_rows(lines: list[str]) -> list[dict]:
    """The rows of journal lines (a line cut by a kill mid-write is skipped)."""
    rows = []
    for line in lines:
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def read_journal(path: Path) -> tuple[dict, list[dict]]:
    """A run journal's header and its finished runs (a line cut by a kill mid-write is skipped)."""
    lines = path.read_text().splitlines()
    return (json.loads(lines[0]) if lines else {}), journal_rows(lines[1:])


def _resumed_rows(path: Path, study_key: str, log) -> dict[tuple, dict]:
    """The runs already finished by this same study (``study_key``), or none."""
    if not path.exists():
        return {}
    header, finished = read_journal(path)
    if header.get("study_key") != study_key:
        if log:
            log(f"{path}: runs of another study (scale, methods or sources differ); starting afresh")
        return {}
    rows = {_run_key(row): row for row in finished}  # a run cut by a kill is redone
    if log:
        log(f"{path}: resuming, {len(rows)} runs already done")
    return rows


def study_sources(scale: Scale, evaluator: Evaluator, families, methods, cache: Path, log=print
                  ) -> tuple[dict[tuple[str, str], LatentSkills], dict]:
    """Every family's sources for every policy class the methods use, and what is known of them."""
    sources: dict[tuple[str, str], LatentSkills] = {}
    info: dict[str, dict] = {}
    for family in families:
        imitation = imitation_sources(family, scale.sources, cache=cache, log=log)
        # RBF+PD transfer runs from the refined sources; the competitors' refinement aims at their success
        rbf_pd = refined_sources(family, imitation, evaluator, scale.refine_budget, cache=cache, log=log)
        sources[(family, "rbf_pd")] = rbf_pd
        info[family] = {"success": {"rbf_pd": source_success(family, rbf_pd, "rbf_pd")},
                        "refinement": rbf_pd.metadata.get("refinement"), "ranks": rbf_pd.metadata.get("ranks"),
                        "rank_rule": rbf_pd.metadata.get("rank_rule"),
                        "imitation_ranks": imitation.metadata.get("ranks"),
                        "span_angle_to_matrix_deg": span_angle_to_matrix(rbf_pd, policy_class("rbf_pd").row_scales),
                        "clone_refinement": {}}
        for label in methods:
            policy = METHODS[label][1]
            if policy != "rbf_pd" and (family, policy) not in sources:
                clones = cloned_sources(family, policy, imitation, cache, scale.fcnn_evaluations, log=log)
                refined = refined_clones(family, policy, clones, evaluator,
                                         info[family]["success"]["rbf_pd"] - CLONE_SUCCESS_GAP,
                                         scale.clone_refine_cap, scale.clone_refine_round, cache=cache, log=log)
                sources[(family, policy)] = refined
                info[family]["success"][policy] = source_success(family, refined, policy)
                info[family]["clone_refinement"][policy] = refined.metadata["clone_refinement"]
        if log:
            log(f"sources of {family}: ranks {info[family].get('ranks')}, success on their own tasks " +
                ", ".join(f"{k} {v:.0%}" for k, v in info[family]["success"].items()))
    return sources, info


def transfer_study(scale: Scale, evaluator: Evaluator, out: Path, families=FAMILIES, methods=TRANSFER_METHODS,
                   cache: str | Path = "out/sources", log=print, pairs=None) -> dict:
    """Every (source, target) pair of ``families`` (or only ``pairs``) with every method; writes
    transfer.json/.csv. Source policies are cached in ``cache`` (files named by family, class and count)."""
    cache = Path(cache)
    started = time.perf_counter()
    pairs = [tuple(p) for p in pairs] if pairs is not None else [(s, t) for s in families for t in families]
    used = [f for f in families if any(f in p for p in pairs)]
    sources, info = study_sources(scale, evaluator, [f for f in used if any(p[0] == f for p in pairs)], methods,
                                  cache, log)
    runs = []
    for target in used:
        for label in methods:
            for seed in scale.seeds:
                for source in (used if needs_sources(METHODS[label][0]) else [None]):
                    if (source, target) in pairs or (source is None and any(p[1] == target for p in pairs)):
                        runs.append((source, target, label, seed))
    every_pair = len(pairs) == len(families) ** 2
    fingerprints = sorted((f"{k[0]}/{k[1]}", v.metadata.get("fingerprint", "")) for k, v in sources.items())
    key_parts = [scale.__dict__, list(families), list(methods), *([] if every_pair else [pairs]), fingerprints]
    study_key = hashlib.sha1(json.dumps(key_parts).encode()).hexdigest()
    out.mkdir(parents=True, exist_ok=True)
    runs_path = out / RUNS_FILE
    done = _resumed_rows(runs_path, study_key, log)
    if not done:
        runs_path.write_text(json.dumps({"study_key": study_key}) + "\n")
    todo = [run for run in runs if (run[0] or "-", *run[1:]) not in done]
    progress = StudyProgress(len(todo) * scale.budget, log)  # runs done before: not part of this session's rate
    calls = []
    for source, target, label, seed in todo:
        method, policy, options = METHODS[label]
        calls.append((seed_targets(target, scale.targets, seed), method, scale.budget, seed,
                      None if source is None else sources[(source, policy)], policy, options))
    finished = whole_runs(evaluator, timed_learn, calls)
    with open(runs_path, "a") as journal:
        for i, (result, wall) in finished:
            source, target, label, seed = todo[i]
            row = run_row(source or "-", target, label, seed, scale.targets, result, wall)
            done[(source or "-", target, label, seed)] = row
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            progress.add(result.rollouts_used, f"{source or '(none)'} -> {target} {label} seed {seed}: "
                         f"success {result.success_rate:.0%}, total cost {result.total_cost:.0f}")
    rows = [done[(source or "-", target, label, seed)] for source, target, label, seed in runs]
    study = {"scale": scale.__dict__, "families": used, "pairs": [list(p) for p in pairs], "methods": list(methods),
             "machine": machine_description(evaluator),
             "source_success": {f: i["success"] for f, i in info.items()}, "sources": info,
             "wall_s": time.perf_counter() - started, "runs": rows}
    (out / "transfer.json").write_text(json.dumps(study))
    write_summary_csv(study, out / "transfer.csv")
    return study


def write_summary_csv(study: dict, path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["source", "target", "method", "seeds", "success_rate", "total_cost_mean", "total_cost_std"])
        for source in study["families"]:
            for target in study["families"]:
                for label in study["methods"]:
                    rows = pair_rows(study, source, target, label)
                    if rows:
                        totals = [r["total_cost"] for r in rows]
                        writer.writerow([source, target, label, len(rows),
                                         f"{np.mean([r['success_rate'] for r in rows]):.3f}",
                                         f"{np.mean(totals):.1f}", f"{np.std(totals):.1f}"])
