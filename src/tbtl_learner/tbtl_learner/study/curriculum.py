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
from tbtl_learner.study.schema import METHODS, Scale, learn, machine_description
from tbtl_sim.core.tasks import target_variants


def curriculum(families=("reach", "throw", "bic"), target_count: int = 8, pretrain: int = 6000, budget: int = 4000,
               seed: int = 0, evaluator: Evaluator | None = None, log=print, transfer_method: str = "tensor",
               baseline: bool = True) -> dict:
    """CL: multi-task RL on the first family from a random latent basis, then transfer family by family
    by ``transfer_method`` (a study method label; the pretraining budget split evenly), then ``budget``
    on the last; NC (with ``baseline``): the same total on the last family alone, from a random latent
    basis. No demonstrations anywhere."""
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
    cl_final = result
    run = {"families": stages, "targets": target_count, "pretrain": pretrain, "budget": budget, "seed": seed,
           "transfer_method": transfer_method, "cl_success": cl_final.success_rate,
           "cl_first_90_at": next((r for r, fam, _, s in curve_cl if fam == stages[-1] and s >= 0.9), None),
           "cl_last_stage_cost": cl_final.total_cost, "curve_cl": curve_cl}
    if baseline:
        nc = learn(target_variants(stages[-1], target_count), "latent", pretrain + budget, seed, evaluator, None, log)
        curve_nc = [(p.rollouts_used, p.mean_cost, p.success_rate) for p in nc.history]
        run.update({"nc_success": nc.success_rate, "nc_first_90_at": next((r for r, _, s in curve_nc if s >= 0.9), None),
                    "nc_cost_same_trials": float(sum(c * n for (r, c, _), n in zip(
                        curve_nc, np.diff([0] + [r for r, _, _ in curve_nc])) if r > pretrain)),
                    "curve_nc": curve_nc})
    return {**run, "wall_s": time.perf_counter() - started}


def curriculum_file(transfer_method: str = "tensor") -> str:
    return "curriculum.json" if transfer_method == "tensor" else f"curriculum_{transfer_method}.json"


def curriculum_study(scale: Scale, evaluator: Evaluator, out: Path, log=print, transfer_method: str = "tensor") -> dict:
    started = time.perf_counter()
    runs = []
    for seed in scale.curriculum_seeds:
        runs.append(curriculum(target_count=scale.curriculum_targets, pretrain=scale.curriculum_pretrain,
                               budget=scale.curriculum_budget, seed=seed, evaluator=evaluator, log=log,
                               transfer_method=transfer_method, baseline=transfer_method == "tensor"))
        if log:
            r = runs[-1]
            log(f"curriculum ({transfer_method}) seed {seed}: CL {r['cl_success']:.0%} (first >= 90% at "
                f"{r['cl_first_90_at']})" + (f", NC {r['nc_success']:.0%} (first >= 90% at {r['nc_first_90_at']})"
                                             if "nc_success" in r else "") + f", {r['wall_s'] / 60:.1f} min")
    study = {"scale": scale.__dict__, "machine": machine_description(evaluator), "transfer_method": transfer_method,
             "wall_s": time.perf_counter() - started, "runs": runs}
    out.mkdir(parents=True, exist_ok=True)
    (out / curriculum_file(transfer_method)).write_text(json.dumps(study))
    return study
