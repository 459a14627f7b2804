"""The curriculum study (paper Sec. 4.4): Reach -> Throw -> BIC against no curriculum, no demonstrations.

The paper's curriculum transfers stage to stage by Tensor; ``transfer_method="shaped"`` runs the same
curriculum with ours (Shaped with the study's options) and writes ``curriculum_shaped.json``; the
no-curriculum baseline is the same for both, so that run leaves it to ``curriculum.json``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import Evaluator
from tbtl_learner.core.latent_skills import latent_skills_by_rule
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.sources import SOURCE_RANK
from tbtl_learner.study.schema import METHODS, Scale, learn, machine_description, whole_runs
from tbtl_sim.core.tasks import target_variants


def curriculum(families=("reach", "throw", "bic"), target_count: int = 8, pretrain: int = 6000, budget: int = 4000,
               seed: int = 0, evaluator: Evaluator | None = None, log=print, transfer_method: str = "tensor") -> dict:
    """CL: multi-task RL on the first family from a random latent basis, then transfer family by family
    by ``transfer_method`` (a study method label; the pretraining budget split evenly), then ``budget``
    on the last. No demonstrations anywhere."""
    started = time.perf_counter()
    stages = list(families)
    per_stage = pretrain // (len(stages) - 1)
    sources = None
    curve_cl, offset = [], 0
    for i, family in enumerate(stages):
        targets = target_variants(family, target_count)
        stage_budget = per_stage if i < len(stages) - 1 else budget
        method, _, options = ("latent", "rbf_pd", {}) if sources is None else METHODS[transfer_method]
        result = learn(targets, method, stage_budget, seed, evaluator, sources, log, **options)
        if log:
            log(f"curriculum seed {seed} stage {family} ({method}): success {result.success_rate:.0%} "
                f"after {result.rollouts_used} rollouts")
        curve_cl += [(offset + p.rollouts_used, family, p.mean_cost, p.success_rate) for p in result.history]
        offset += result.rollouts_used
        sources = latent_skills_by_rule(result.weights, SOURCE_RANK, policy_class("rbf_pd").row_scales, seed,
                                        metadata={"families": stages[: i + 1]})
    return {"families": stages, "targets": target_count, "pretrain": pretrain, "budget": budget, "seed": seed,
            "transfer_method": transfer_method, "cl_success": result.success_rate,
            "cl_first_90_at": next((r for r, fam, _, s in curve_cl if fam == stages[-1] and s >= 0.9), None),
            "cl_last_stage_cost": result.total_cost, "curve_cl": curve_cl, "wall_s": time.perf_counter() - started}


def no_curriculum(family: str = "bic", target_count: int = 8, pretrain: int = 6000, budget: int = 4000, seed: int = 0,
                  evaluator: Evaluator | None = None, log=print) -> dict:
    """NC, the curriculum's baseline: ``pretrain + budget`` trials of multi-task RL on the last family alone, from a
    random latent basis; its cost over the trials past ``pretrain`` (those CL spends on that family)."""
    started = time.perf_counter()
    nc = learn(target_variants(family, target_count), "latent", pretrain + budget, seed, evaluator, None, log)
    curve_nc = [(p.rollouts_used, p.mean_cost, p.success_rate) for p in nc.history]
    trials = np.diff([0] + [r for r, _, _ in curve_nc])
    return {"nc_success": nc.success_rate, "nc_first_90_at": next((r for r, _, s in curve_nc if s >= 0.9), None),
            "nc_cost_same_trials": float(sum(c * n for (r, c, _), n in zip(curve_nc, trials) if r > pretrain)),
            "curve_nc": curve_nc, "wall_s": time.perf_counter() - started}


def _curriculum_unit(evaluator: Evaluator, kind: str, options: dict) -> dict:
    """One of the curriculum study's independent runs (a ``whole_runs`` call): a CL chain or an NC run."""
    return (curriculum if kind == "cl" else no_curriculum)(evaluator=evaluator, log=None, **options)


def curriculum_file(transfer_method: str = "tensor") -> str:
    return "curriculum.json" if transfer_method == "tensor" else f"curriculum_{transfer_method}.json"


def curriculum_study(scale: Scale, evaluator: Evaluator, out: Path, log=print, transfer_method: str = "tensor") -> dict:
    """Every seed's CL chain and (for Tensor, the paper's) its NC run, each an independent whole run (in the pool's
    workers where it offers them: no barrier per generation); writes ``curriculum_file(transfer_method)``. A seed's
    ``wall_s`` is its CL chain's time plus its NC run's, on whatever worker ran them."""
    started = time.perf_counter()
    sizes = {"target_count": scale.curriculum_targets, "pretrain": scale.curriculum_pretrain,
             "budget": scale.curriculum_budget}
    # The NC runs first: the longest runs first (all their trials on the last family, ball-in-cup's, the dearest),
    # so that the workers finish about together
    calls = [("nc", {**sizes, "seed": seed}) for seed in scale.curriculum_seeds] if transfer_method == "tensor" else []
    calls += [("cl", {**sizes, "seed": seed, "transfer_method": transfer_method}) for seed in scale.curriculum_seeds]
    runs = {seed: {} for seed in scale.curriculum_seeds}
    for i, result in whole_runs(evaluator, _curriculum_unit, calls):
        kind, options = calls[i]
        run = runs[options["seed"]]
        run.update({**result, "wall_s": run.get("wall_s", 0.0) + result["wall_s"]})
        if log:
            what = (f"CL {result['cl_success']:.0%} (first >= 90% at {result['cl_first_90_at']})" if kind == "cl" else
                    f"NC {result['nc_success']:.0%} (first >= 90% at {result['nc_first_90_at']})")
            log(f"curriculum ({transfer_method}) seed {options['seed']}: {what}, {result['wall_s'] / 60:.1f} min")
    study = {"scale": scale.__dict__, "machine": machine_description(evaluator), "transfer_method": transfer_method,
             "wall_s": time.perf_counter() - started, "runs": list(runs.values())}
    out.mkdir(parents=True, exist_ok=True)
    (out / curriculum_file(transfer_method)).write_text(json.dumps(study))
    return study
