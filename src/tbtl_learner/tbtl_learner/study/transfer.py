"""The transfer study (paper Secs. 4.2 and 4.3): every (source, target) family pair with every method.

Sources: the source family's first ``Scale.sources`` variants; RBF+PD sources are imitation fits
of computed demonstrations, competitor sources behavioural clones of those
(:mod:`tbtl_learner.core.sources`), cached under ``cache``. Seed s learns the target variants
``s*T .. s*T+T-1`` of the family's 50, so seeds also sample different targets. Every method gets
the same rollout budget on the same targets with the same seeds; Scratch does not depend on the
source, so it is run once per target family and seed. Writes ``transfer.json`` (every run, with
learning curves) and ``transfer.csv`` (one row per pair and method).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import Evaluator
from tbtl_learner.core.latent_skills import LatentSkills
from tbtl_learner.core.learning import LearnResult
from tbtl_learner.core.sources import cloned_sources, imitation_sources, source_success
from tbtl_learner.study.schema import (
    METHODS,
    Scale,
    StudyProgress,
    learn,
    machine_description,
    pair_rows,
    seed_targets,
)
from tbtl_sim.core.families import FAMILIES


def _row(source: str, target: str, label: str, seed: int, targets: int, result: LearnResult, wall: float) -> dict:
    method, policy, _ = METHODS[label]
    return {
        "source": source, "target": target, "method": label, "learner": method, "policy": policy, "seed": seed,
        "targets": targets, "rollouts": result.rollouts_used, "success_rate": result.success_rate,
        "total_cost": result.total_cost, "final_costs": result.costs.tolist(), "wall_s": wall,
        "curve": [(p.rollouts_used, p.mean_cost, p.success_rate) for p in result.history],
        **({"weights": np.round(result.weights, 6).tolist()} if label.startswith("tensor") else {}),
    }


def transfer_study(scale: Scale, evaluator: Evaluator, out: Path, families=FAMILIES, methods=tuple(METHODS),
                   cache: str | Path = "out/sources", log=print) -> dict:
    """Every (source, target) pair of ``families`` with every method; writes transfer.json/.csv.
    Source policies are cached in ``cache`` (files named by family, class and count)."""
    cache = Path(cache)
    started = time.perf_counter()
    sources: dict[tuple[str, str], LatentSkills] = {}
    source_rates: dict[str, dict[str, float]] = {}
    for family in families:
        rbf_pd = imitation_sources(family, scale.sources, cache=cache, log=log)
        sources[(family, "rbf_pd")] = rbf_pd
        source_rates[family] = {"rbf_pd": source_success(family, rbf_pd, "rbf_pd")}
        for label in methods:
            policy = METHODS[label][1]
            if policy != "rbf_pd" and (family, policy) not in sources:
                sources[(family, policy)] = cloned_sources(family, policy, rbf_pd, cache, scale.fcnn_evaluations,
                                                           log=log)
                source_rates[family][policy] = source_success(family, sources[(family, policy)], policy)
        if log:
            log(f"sources of {family}: success on their own tasks " +
                ", ".join(f"{k} {v:.0%}" for k, v in source_rates[family].items()))
    runs = []
    for target in families:
        for label in methods:
            for seed in scale.seeds:
                for source in ([None] if label == "scratch" else families):
                    runs.append((source, target, label, seed))
    progress = StudyProgress(len(runs) * scale.budget, log)
    rows = []
    for source, target, label, seed in runs:
        method, policy, options = METHODS[label]
        targets = seed_targets(target, scale.targets, seed)
        began = time.perf_counter()
        result = learn(targets, method, scale.budget, seed, evaluator,
                       None if source is None else sources[(source, policy)], policy=policy, label=label, **options)
        rows.append(_row(source or "-", target, label, seed, scale.targets, result, time.perf_counter() - began))
        progress.add(result.rollouts_used, f"{source or '(none)'} -> {target} {label} seed {seed}: "
                     f"success {result.success_rate:.0%}, total cost {result.total_cost:.0f}")
    study = {"scale": scale.__dict__, "families": list(families), "methods": list(methods),
             "machine": machine_description(evaluator),
             "source_success": source_rates, "wall_s": time.perf_counter() - started, "runs": rows}
    out.mkdir(parents=True, exist_ok=True)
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
