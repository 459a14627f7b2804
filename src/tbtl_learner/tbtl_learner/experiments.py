"""Transfer experiments and the curriculum (paper Secs. 4.2 and 4.4), with a command line.

    python -m tbtl_learner.experiments transfer --source throw --target bic [--targets 4] [--budget 2000]
    python -m tbtl_learner.experiments curriculum [--targets 8] [--pretrain 6000] [--budget 4000]

Sources are the imitation-fitted policies of a family's 16 source variants (computed
demonstrations, ``tbtl_learner.demonstrations``), factorised into latent skills; they are cached
as latent-skill artifacts under ``--cache`` (default ``out/sources``). Targets are the family's
target variants (a seeded draw disjoint from the sources). Every method gets the same rollout
budget on the same targets with the same seeds.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.demonstrations import imitation_policy
from tbtl_learner.evaluation import Evaluator, make_evaluator
from tbtl_learner.latent_skills import (
    LatentSkills,
    extract_latent_skills,
    load_latent_skills,
    save_latent_skills,
)
from tbtl_learner.learning import LearnConfig, LearnResult, TransferLearner
from tbtl_sim.physics import ArmWorld
from tbtl_sim.tasks import FAMILIES, source_variants, target_variants

TRANSFER_METHODS = ("scratch", "direct", "matrix", "tensor")


def imitation_sources(family: str, count: int = 16, rank: int = 8, cache: str | Path | None = None) -> LatentSkills:
    """Latent skills of the imitation-fitted policies of ``family``'s first ``count`` source variants."""
    path = Path(cache) / f"{family}_imitation_{count}.npz" if cache else None
    if path is not None and path.exists():
        return load_latent_skills(path)
    variants = source_variants(family, count)
    with ArmWorld() as world:
        weights = [imitation_policy(v, world, seed=i) for i, v in enumerate(variants)]
    skills = extract_latent_skills(weights, rank, metadata={
        "families": [family], "source": "imitation of computed demonstrations",
        "source_parameters": [v.named() for v in variants]})
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def learn(targets, method: str, budget: int, seed: int, evaluator: Evaluator, sources: LatentSkills | None = None,
          log=None, **config) -> LearnResult:
    learner = TransferLearner(targets, LearnConfig(method=method, budget=budget, seed=seed, **config), sources)

    def report(p) -> None:
        if log is not None and (p.generation % 10 == 0 or learner.finished):
            log(f"  [{method} seed {seed}] gen {p.generation} rollouts {p.rollouts_used}/{budget} "
                f"mean {p.mean_cost:.1f} best {p.best_cost:.1f} success {p.success_rate:.0%}")

    return learner.run(evaluator, on_progress=report)


def transfer(source: str, target: str, target_count: int, budget: int, seeds: list[int], evaluator: Evaluator,
             methods=TRANSFER_METHODS, cache: str | Path | None = "out/sources", log=print) -> list[dict]:
    """Each method on the same ``target_count`` targets and seeds; a row per (method, seed)."""
    sources = imitation_sources(source, cache=cache)
    targets = target_variants(target, target_count)
    rows = []
    for method in methods:
        for seed in seeds:
            started = time.perf_counter()
            result = learn(targets, method, budget, seed, evaluator, sources, log)
            rows.append({
                "source": source, "target": target, "method": method, "seed": seed, "targets": target_count,
                "budget": budget, "rollouts": result.rollouts_used, "success_rate": result.success_rate,
                "total_cost": result.total_cost, "mean_cost_per_rollout": result.total_cost / result.rollouts_used,
                "final_costs": result.costs.tolist(), "wall_s": time.perf_counter() - started,
                "curve": [(p.rollouts_used, p.mean_cost, p.success_rate) for p in result.history],
            })
            if log:
                log(f"{source}->{target} {method} seed {seed}: success {result.success_rate:.0%}, "
                    f"total cost {result.total_cost:.0f} over {result.rollouts_used} rollouts")
    return rows


def curriculum(families=("reach", "throw", "bic"), target_count: int = 8, pretrain: int = 6000, budget: int = 4000,
               seed: int = 0, evaluator: Evaluator | None = None, log=print) -> dict:
    """CL: multi-task RL on the first family from a random latent basis, then tensor transfer family by
    family (the pretraining budget split evenly), then ``budget`` on the last; NC: the same total on
    the last family alone, from a random latent basis. No demonstrations anywhere."""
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
            log(f"curriculum stage {family} ({method}): success {result.success_rate:.0%} "
                f"after {result.rollouts_used} rollouts")
        curve_cl += [(offset + p.rollouts_used, family, p.mean_cost, p.success_rate) for p in result.history]
        offset += result.rollouts_used
        sources = extract_latent_skills(result.weights, metadata={"families": stages[: i + 1]})
    cl_final = result
    nc = learn(target_variants(stages[-1], target_count), "latent", pretrain + budget, seed, evaluator, None, log)
    first_90 = next((r for r, fam, _, s in curve_cl if fam == stages[-1] and s >= 0.9), None)
    return {
        "families": stages, "targets": target_count, "pretrain": pretrain, "budget": budget, "seed": seed,
        "cl_success": cl_final.success_rate, "nc_success": nc.success_rate, "cl_first_90_at": first_90,
        "curve_cl": curve_cl, "curve_nc": [(p.rollouts_used, p.mean_cost, p.success_rate) for p in nc.history],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    t = sub.add_parser("transfer", help="the four methods from one source family to one target family")
    t.add_argument("--source", choices=FAMILIES, required=True)
    t.add_argument("--target", choices=FAMILIES, required=True)
    t.add_argument("--targets", type=int, default=4, help="target variants learned (default 4)")
    t.add_argument("--budget", type=int, default=2000, help="rollouts per method and seed (default 2000)")
    t.add_argument("--seeds", type=int, nargs="+", default=[0])
    t.add_argument("--methods", nargs="+", default=list(TRANSFER_METHODS), choices=TRANSFER_METHODS)
    c = sub.add_parser("curriculum", help="Reach -> Throw -> BIC against no curriculum")
    c.add_argument("--targets", type=int, default=8)
    c.add_argument("--pretrain", type=int, default=6000)
    c.add_argument("--budget", type=int, default=4000)
    c.add_argument("--seed", type=int, default=0)
    for p in (t, c):
        p.add_argument("--evaluator", default="pool", choices=["inprocess", "pool"])
        p.add_argument("--workers", type=int, default=None)
        p.add_argument("--out", default="out/experiments", help="folder for the JSON results")
    args = parser.parse_args(argv)
    evaluator = make_evaluator(args.evaluator, args.workers) if args.evaluator == "pool" else make_evaluator()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        if args.command == "transfer":
            rows = transfer(args.source, args.target, args.targets, args.budget, args.seeds, evaluator, args.methods)
            path = out / f"transfer_{args.source}_{args.target}.json"
            path.write_text(json.dumps(rows, indent=1))
            print(f"\n{args.source} -> {args.target}, {args.targets} targets, {args.budget} rollouts each:")
            for method in args.methods:
                mine = [r for r in rows if r["method"] == method]
                print(f"  {method:8s} success {np.mean([r['success_rate'] for r in mine]):5.0%}  "
                      f"total cost {np.mean([r['total_cost'] for r in mine]):10.0f}")
        else:
            summary = curriculum(target_count=args.targets, pretrain=args.pretrain, budget=args.budget,
                                 seed=args.seed, evaluator=evaluator)
            path = out / "curriculum.json"
            path.write_text(json.dumps(summary, indent=1))
            print(f"\ncurriculum BIC success {summary['cl_success']:.0%} (first >= 90% at "
                  f"{summary['cl_first_90_at']} rollouts); no curriculum {summary['nc_success']:.0%}")
        print(f"wrote {path}")
    finally:
        evaluator.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
