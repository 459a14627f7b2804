"""The paper's experiments (Secs. 4.2-4.4) at a full and a ``--quick`` scale, with a command line.

    python -m tbtl_learner.experiments transfer   [--quick]  # Sec. 4.2 + 4.3: 16 pairs, every method
    python -m tbtl_learner.experiments curriculum [--quick]  # Sec. 4.4: Reach -> Throw -> BIC vs none
    python -m tbtl_learner.experiments validate   [--out D]  # a sample of the policies over ROS
    python -m tbtl_learner.experiments report     [--out D]  # results/REPORT.md and the pictures
    python -m tbtl_learner.experiments all        [--quick]  # the four above

Transfer: every family as source and as target (16 pairs). Methods: Scratch, Direct, Matrix and
Tensor on the RBF+PD network (Sec. 4.2); ours, Tensor-best (s initialised from each target's best
source) and Tensor-wide (the L phases explore at sigma_l 0.5 instead of 0.2); the competitors
ELLA, RBF-ELLA and FCNN, each with its matrix transfer (Sec. 4.3).
Sources: the 16 source variants of the source family; RBF+PD sources are imitation fits of
computed demonstrations, competitor sources are behavioural clones of those
(``tbtl_learner.cloning``); all are cached under ``out/sources``. Seed s learns the target
variants ``s*T .. s*T+T-1`` of the family's 50, so seeds also sample different targets. Every
method gets the same rollout budget on the same targets with the same seeds. Scratch does not
depend on the source, so it is run once per target family and seed.

Results are JSON (every run, with learning curves) and CSV (one row per pair and method) under
``--out`` (default ``results/study``; ``out/study-quick`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tbtl_learner.cloning import clone_policy
from tbtl_learner.demonstrations import imitation_policy
from tbtl_learner.evaluation import Evaluator, make_evaluator
from tbtl_learner.latent_skills import LatentSkills, extract_latent_skills, load_latent_skills, save_latent_skills
from tbtl_learner.learning import LearnConfig, LearnResult, TransferLearner
from tbtl_learner.rollout import InProcessRollout
from tbtl_sim.physics import ArmWorld
from tbtl_sim.tasks import FAMILIES, TARGET_COUNT, family_spec, source_variants, target_variants

# label: (learning method, policy class, learner options). The paper's four on RBF+PD; ours:
# tensor_best (Algorithm 1 with each target's s initialised from its best source instead of a
# random one: one rollout of every source per target, charged to the budget) and tensor_wide
# (Algorithm 1 with the L phases exploring at sigma_l 0.5 instead of 0.2: about the W step of
# Scratch and Direct's sigma_w 1, which catching tasks need; TASK_NOTES.md item 3); the competitors.
METHODS = {
    "scratch": ("scratch", "rbf_pd", {}),
    "direct": ("direct", "rbf_pd", {}),
    "matrix": ("matrix", "rbf_pd", {}),
    "tensor": ("tensor", "rbf_pd", {}),
    "tensor_best": ("tensor", "rbf_pd", {"s_init": "best"}),
    "tensor_wide": ("tensor", "rbf_pd", {"sigma_l": 0.5}),
    "ella": ("matrix", "ella", {}),
    "rbf_ella": ("matrix", "rbf_ella", {}),
    "fcnn": ("matrix", "fcnn", {}),
}
PAPER_METHODS = ("scratch", "direct", "matrix", "tensor")
OURS = ("tensor_best", "tensor_wide")
COMPETITORS = ("ella", "rbf_ella", "fcnn")


@dataclass(frozen=True)
class Scale:
    """How big a study is."""

    targets: int = 4  # target variants per run
    budget: int = 1500  # rollouts per run (all targets together)
    seeds: tuple[int, ...] = (0, 1)
    sources: int = 16  # source variants per family
    fcnn_evaluations: int = 6000  # pycma evaluations per FCNN clone
    curriculum_targets: int = 8
    curriculum_pretrain: int = 6000
    curriculum_budget: int = 4000
    curriculum_seeds: tuple[int, ...] = (0, 1)


FULL = Scale()
QUICK = Scale(targets=1, budget=40, seeds=(0,), sources=4, fcnn_evaluations=300, curriculum_targets=2,
              curriculum_pretrain=240, curriculum_budget=160, curriculum_seeds=(0,))


class Progress:
    """Prints what is done, the rate and the ETA of a study measured in rollouts."""

    def __init__(self, total_rollouts: int, log=print) -> None:
        self.total = total_rollouts
        self.done = 0
        self.started = time.perf_counter()
        self.log = log

    def add(self, rollouts: int, message: str) -> None:
        self.done += rollouts
        elapsed = time.perf_counter() - self.started
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        if self.log:
            self.log(f"[{self.done}/{self.total} rollouts, {rate:.0f}/s, {elapsed / 60:.1f} min, "
                     f"ETA {eta / 60:.1f} min] {message}")


# ---------------------------------------------------------------------------------------- sources
def source_fingerprint(family: str, policy: str = "rbf_pd") -> str:
    """What cached sources depend on: the family's constants and the code of the world, the tasks,
    the demonstrations and (competitors) the cloning. A cache whose fingerprint differs is rebuilt."""
    import tbtl_learner.cloning
    import tbtl_learner.demonstrations
    import tbtl_sim.physics
    import tbtl_sim.tasks

    modules = [tbtl_sim.physics, tbtl_sim.tasks, tbtl_learner.demonstrations]
    if policy != "rbf_pd":
        modules.append(tbtl_learner.cloning)
    digest = hashlib.sha1(repr((family_spec(family), policy)).encode())
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()[:16]


def _cached(path: Path | None, fingerprint: str) -> LatentSkills | None:
    if path is None or not path.exists():
        return None
    skills = load_latent_skills(path)
    if skills.metadata.get("fingerprint") == fingerprint:
        return skills
    print(f"{path}: made by other task or demonstration code; rebuilding it", flush=True)
    return None


def imitation_sources(family: str, count: int = 16, rank: int = 8, cache: str | Path | None = None) -> LatentSkills:
    """Latent skills of the imitation-fitted policies of ``family``'s first ``count`` source variants."""
    path = Path(cache) / f"{family}_imitation_{count}.npz" if cache else None
    fingerprint = source_fingerprint(family)
    cached = _cached(path, fingerprint)
    if cached is not None:
        return cached
    variants = source_variants(family, count)
    with ArmWorld() as world:
        weights = [imitation_policy(v, world, seed=i) for i, v in enumerate(variants)]
    skills = extract_latent_skills(weights, rank, metadata={
        "families": [family], "policy": "rbf_pd", "source": "imitation of computed demonstrations",
        "fingerprint": fingerprint, "source_parameters": [v.named() for v in variants]})
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def cloned_sources(family: str, policy: str, rbf_pd: LatentSkills, cache: str | Path | None = None,
                   fcnn_evaluations: int = 6000) -> LatentSkills:
    """Source policies of class ``policy`` cloned from the RBF+PD sources' behaviour (Sec. 4.3)."""
    count = len(rbf_pd.source_weights)
    path = Path(cache) / f"{family}_{policy}_{count}.npz" if cache else None
    fingerprint = source_fingerprint(family, policy)
    cached = _cached(path, fingerprint)
    if cached is not None:
        return cached
    variants = source_variants(family, count)
    rollout = InProcessRollout()
    try:
        weights = [clone_policy(policy, rollout, v, w, seed=i, fcnn_evaluations=fcnn_evaluations)
                   for i, (v, w) in enumerate(zip(variants, rbf_pd.source_weights))]
    finally:
        rollout.close()
    skills = extract_latent_skills(weights, 8, metadata={
        "families": [family], "policy": policy, "source": "behavioural clones of the RBF+PD sources",
        "fingerprint": fingerprint, "source_parameters": [v.named() for v in variants]})
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def source_success(family: str, skills: LatentSkills, policy: str) -> float:
    """Share of the source policies that succeed on their own source task."""
    rollout = InProcessRollout()
    try:
        variants = source_variants(family, len(skills.source_weights))
        return float(np.mean([rollout(v, w, policy=policy).result.success
                              for v, w in zip(variants, skills.source_weights)]))
    finally:
        rollout.close()


# ---------------------------------------------------------------------------------------- learning
def learn(targets, method: str, budget: int, seed: int, evaluator: Evaluator, sources: LatentSkills | None = None,
          log=None, policy: str = "rbf_pd", label: str = "", **config) -> LearnResult:
    learner = TransferLearner(targets, LearnConfig(method=method, policy=policy, budget=budget, seed=seed, **config),
                              sources)

    def report(p) -> None:
        if log is not None and (p.generation % 10 == 0 or learner.finished):
            log(f"  [{label or method} seed {seed}] gen {p.generation} rollouts {p.rollouts_used}/{budget} "
                f"mean {p.mean_cost:.1f} best {p.best_cost:.1f} success {p.success_rate:.0%}")

    return learner.run(evaluator, on_progress=report)


def seed_targets(family: str, count: int, seed: int) -> list:
    """Seed ``seed``'s target variants: ``count`` consecutive ones of the family's 50, by seed."""
    variants = target_variants(family, TARGET_COUNT)
    return [variants[(seed * count + i) % TARGET_COUNT] for i in range(count)]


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
        rbf_pd = imitation_sources(family, scale.sources, cache=cache)
        sources[(family, "rbf_pd")] = rbf_pd
        source_rates[family] = {"rbf_pd": source_success(family, rbf_pd, "rbf_pd")}
        for label in methods:
            policy = METHODS[label][1]
            if policy != "rbf_pd" and (family, policy) not in sources:
                sources[(family, policy)] = cloned_sources(family, policy, rbf_pd, cache, scale.fcnn_evaluations)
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
    progress = Progress(len(runs) * scale.budget, log)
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
             "source_success": source_rates, "wall_s": time.perf_counter() - started, "runs": rows}
    out.mkdir(parents=True, exist_ok=True)
    (out / "transfer.json").write_text(json.dumps(study))
    write_summary_csv(study, out / "transfer.csv")
    return study


def pair_rows(study: dict, source: str, target: str, label: str) -> list[dict]:
    """The runs of one method on one pair (Scratch: its runs on the target, whatever the source)."""
    return [r for r in study["runs"] if r["target"] == target and r["method"] == label
            and (label == "scratch" or r["source"] == source)]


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


# ---------------------------------------------------------------------------------------- curriculum
def curriculum(families=("reach", "throw", "bic"), target_count: int = 8, pretrain: int = 6000, budget: int = 4000,
               seed: int = 0, evaluator: Evaluator | None = None, log=print) -> dict:
    """CL: multi-task RL on the first family from a random latent basis, then tensor transfer family by
    family (the pretraining budget split evenly), then ``budget`` on the last; NC: the same total on
    the last family alone, from a random latent basis. No demonstrations anywhere."""
    started = time.perf_counter()
    stages = list(families)
    per_stage = pretrain // (len(stages) - 1)
    sources = None
    curve_cl, offset = [], 0
    for i, family in enumerate(stages):
        targets = target_variants(family, target_count)
        stage_budget = per_stage if i < len(stages) - 1 else budget
        method = "latent" if sources is None else "tensor"
        result = learn(targets, method, stage_budget, seed, evaluator, sources, log)
        if log:
            log(f"curriculum seed {seed} stage {family} ({method}): success {result.success_rate:.0%} "
                f"after {result.rollouts_used} rollouts")
        curve_cl += [(offset + p.rollouts_used, family, p.mean_cost, p.success_rate) for p in result.history]
        offset += result.rollouts_used
        sources = extract_latent_skills(result.weights, metadata={"families": stages[: i + 1]})
    cl_final = result
    nc = learn(target_variants(stages[-1], target_count), "latent", pretrain + budget, seed, evaluator, None, log)
    curve_nc = [(p.rollouts_used, p.mean_cost, p.success_rate) for p in nc.history]
    return {
        "families": stages, "targets": target_count, "pretrain": pretrain, "budget": budget, "seed": seed,
        "cl_success": cl_final.success_rate, "nc_success": nc.success_rate,
        "cl_first_90_at": next((r for r, fam, _, s in curve_cl if fam == stages[-1] and s >= 0.9), None),
        "nc_first_90_at": next((r for r, _, s in curve_nc if s >= 0.9), None),
        "cl_last_stage_cost": cl_final.total_cost, "nc_cost_same_trials": float(sum(
            c * n for (r, c, _), n in zip(curve_nc, np.diff([0] + [r for r, _, _ in curve_nc])) if r > pretrain)),
        "curve_cl": curve_cl, "curve_nc": curve_nc, "wall_s": time.perf_counter() - started,
    }


def curriculum_study(scale: Scale, evaluator: Evaluator, out: Path, log=print) -> dict:
    started = time.perf_counter()
    runs = []
    for seed in scale.curriculum_seeds:
        runs.append(curriculum(target_count=scale.curriculum_targets, pretrain=scale.curriculum_pretrain,
                               budget=scale.curriculum_budget, seed=seed, evaluator=evaluator, log=log))
        if log:
            r = runs[-1]
            log(f"curriculum seed {seed}: CL {r['cl_success']:.0%} (first >= 90% at {r['cl_first_90_at']}), "
                f"NC {r['nc_success']:.0%} (first >= 90% at {r['nc_first_90_at']}), {r['wall_s'] / 60:.1f} min")
    study = {"scale": scale.__dict__, "wall_s": time.perf_counter() - started, "runs": runs}
    out.mkdir(parents=True, exist_ok=True)
    (out / "curriculum.json").write_text(json.dumps(study))
    return study


# ---------------------------------------------------------------------------------------- command line
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    commands = {
        "transfer": "Sec. 4.2 + 4.3: the 16 source/target pairs with every method",
        "curriculum": "Sec. 4.4: Reach -> Throw -> BIC against no curriculum",
        "validate": "re-run a sample of the learned policies over ROS (starts a sim and a policy node)",
        "report": "write REPORT.md and the pictures from the JSON results",
        "all": "transfer, curriculum, validate, report",
    }
    for name, text in commands.items():
        p = sub.add_parser(name, help=text)
        p.add_argument("--out", default=None, help="results folder (default results/study, or out/study-quick)")
        if name not in ("report", "validate"):
            p.add_argument("--quick", action="store_true", help="the minutes-long smoke scale")
            p.add_argument("--workers", type=int, default=None, help="worker processes or actors (default: one per core)")
            p.add_argument("--evaluator", choices=["pool", "ray", "inprocess"], default="pool",
                           help="pool: processes on this machine (default); ray: Ray actors; inprocess: one process")
            p.add_argument("--ray-address", default=None, help="a running Ray cluster (default: start Ray locally)")
            p.add_argument("--seeds", type=int, nargs="+", default=None, help="override the scale's seeds")
            p.add_argument("--budget", type=int, default=None, help="override the rollouts per run")
            p.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES))
            p.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS))
    args = parser.parse_args(argv)
    quick = getattr(args, "quick", False)
    out = Path(args.out or ("out/study-quick" if quick else "results/study"))
    if args.command == "report":
        from tbtl_learner.report import write_report

        print(f"wrote {write_report(out)}")
        return 0
    if args.command == "validate":
        from tbtl_learner.validation import validate_over_ros  # the only part that needs rclpy

        validate_over_ros(out)
        return 0
    scale = QUICK if quick else FULL
    if args.seeds:
        scale = Scale(**{**scale.__dict__, "seeds": tuple(args.seeds), "curriculum_seeds": tuple(args.seeds)})
    if args.budget:
        scale = Scale(**{**scale.__dict__, "budget": args.budget})
    options = {"address": args.ray_address} if args.evaluator == "ray" else {}
    evaluator = make_evaluator(args.evaluator, args.workers, **options)
    try:
        if args.command in ("transfer", "all"):
            study = transfer_study(scale, evaluator, out, tuple(args.families), tuple(args.methods))
            print(f"transfer study: {len(study['runs'])} runs in {study['wall_s'] / 60:.1f} min; "
                  f"wrote {out / 'transfer.json'} and {out / 'transfer.csv'}")
        if args.command in ("curriculum", "all"):
            study = curriculum_study(scale, evaluator, out)
            print(f"curriculum study: {len(study['runs'])} seeds in {study['wall_s'] / 60:.1f} min; "
                  f"wrote {out / 'curriculum.json'}")
    finally:
        evaluator.close()
    if args.command == "all":
        from tbtl_learner.report import write_report
        from tbtl_learner.validation import validate_over_ros

        validate_over_ros(out, sample=2 if quick else 8)
        print(f"wrote {write_report(out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
