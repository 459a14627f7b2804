"""The gap to a 7-joint arm: the study's learned policies on the articulated arm, unchanged, then fine-tuned.

Policies: the study's RBF+PD sources of every family (imitation fits refined by constructive MTL, Sec. 3.3; 16 per
family, on their own source tasks), the policies the study learns by RL and keeps. Each runs on the ideal
end-effector and on the KUKA LBR iiwa 14 R820 (:mod:`tbtl_sim.core.arm`: the task-space controller of tbtl_control
within the arm's specified joint limits): success, cost, the flange's tracking error against the commanded motion
(RMS and max, 3-D), the largest orientation error, the control ticks at which a joint's velocity or position limit
bound, and the joint range used. Then, on the arm, for every family: the policies learned on the ideal end-effector
that fail on the arm are refined by CMA-ES from their own policy (direct, ``s_init="own"``) until all of the
family's tasks reach 90% success or the budget is spent: the rollouts to 90% are reported. Beside it, with the same
budget, ours: Shaped's W search from the same policies (``ARM_OURS_OPTIONS``), in which a policy that succeeds on
the arm is tried on each task that still fails there. Written to ``<out>/arm.json``; one bic catch (the first that
succeeds on the arm) is kept tick by tick (joints, flange, reference) for the pictures.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.core.evaluation import Evaluator, RolloutJob
from tbtl_learner.core.methods import new_run
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.core.sources import CLONE_REFINE_SIGMA, imitation_sources, refine_own_policies, refined_sources
from tbtl_learner.study.contextual import FINE_TUNE, FINE_TUNE_OPTIONS, first_at
from tbtl_learner.study.schema import Scale
from tbtl_sim.core.arm import ArticulatedArmWorld
from tbtl_sim.core.episode import EpisodeRecorder
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import source_variants

ARM = PhysicsConfig(arm="iiwa")
ARM_FILE = "arm.json"
# Ours on the arm, chosen before its first run and not tuned on the arm: the contextual fine-tuning's W search (each
# task from its own policy, the searches of solved tasks paused while others fail) with share_solved on, so that a
# motion that has come to fit the arm's limits on one of the family's tasks is tried, once, on each task still failing
ARM_OURS_OPTIONS = {**FINE_TUNE_OPTIONS, "share_solved": True}


def _on_arm(world: ArticulatedArmWorld, variant, weights, keep_ticks: bool = False) -> dict:
    """One episode of an RBF+PD policy on the arm, with the arm's numbers (and its ticks if asked)."""
    controller = policy_class("rbf_pd").make_controller(weights, world.config.control_period)
    recorder = EpisodeRecorder(world, variant)
    controller.start(recorder.times[:-1])
    ticks = {"joints": [world.joint_positions.tolist()], "flange": [world.ee_position.tolist()],
             "reference": [[0.0, 0.0]]} if keep_ticks else None
    for k in range(recorder.ticks):
        recorder.step(controller.act(k, world.ee_position, world.ee_velocity))
        if ticks is not None:
            ticks["joints"].append(world.joint_positions.tolist())
            ticks["flange"].append(world.ee_position.tolist())
            ticks["reference"].append(world.reference_position.tolist())
        if recorder.lost_policy:
            episode = recorder.finish(recorder.end_for_lost_policy())
            break
    else:
        episode = recorder.finish()
    row = {"success": bool(episode.result.success), "cost": float(episode.result.cost),
           "in_cup_at_end": bool(episode.result.in_cup_at_end), "tracking_rms": world.tracking_rms,
           "tracking_max": world.tracking_max, "orientation_error_max": world.orientation_error_max,
           "velocity_limited_ticks": world.velocity_limited_ticks,
           "position_limited_ticks": world.position_limited_ticks,
           "joint_min": world.joint_min.tolist(), "joint_max": world.joint_max.tolist()}
    if ticks is not None:
        row["ticks"] = {**ticks, "ball": episode.trajectory.ball_position.tolist()}
    return row


def arm_study(scale: Scale, evaluator: Evaluator, arm_evaluator: Evaluator, out: Path, cache: str | Path,
              fine_tune_budget: int = 1000, log=print) -> dict:
    """The gap table and the fine-tuning runs (module docstring); ``arm_evaluator`` rolls out on the arm."""
    started = time.perf_counter()
    ideal = InProcessRollout()
    world = ArticulatedArmWorld()
    families, policies = {}, {}
    try:
        for family in FAMILIES:
            imitation = imitation_sources(family, scale.sources, cache=cache, log=log)
            skills = refined_sources(family, imitation, evaluator, scale.refine_budget, cache=cache, log=log)
            variants = source_variants(family, len(skills.source_weights))
            policies[family] = (variants, np.asarray(skills.source_weights), skills)
            rows = []
            for variant, weights in zip(variants, skills.source_weights):
                row = _on_arm(world, variant, weights, keep_ticks=family == "bic")
                reference = ideal(variant, weights).result
                rows.append({**row, "ideal_success": bool(reference.success), "ideal_cost": float(reference.cost)})
            if family == "bic":  # the pictures show the first catch on the arm (or the first episode)
                kept = next((r for r in rows if r["success"]), rows[0])
                for r in rows:
                    if r is not kept:
                        r.pop("ticks")
            families[family] = {"joint_names": world.joint_names, "joint_lower": world.joint_lower.tolist(),
                                "joint_upper": world.joint_upper.tolist(), "policies": rows}
            if log:
                log(f"arm: {family}: {np.mean([r['success'] for r in rows]):.0%} succeed on the arm "
                    f"({np.mean([r['ideal_success'] for r in rows]):.0%} ideal), tracking RMS median "
                    f"{1e3 * np.median([r['tracking_rms'] for r in rows]):.1f} mm")
    finally:
        ideal.close()
        world.close()
    tuned = {family: _fine_tune(*policies[family][:2], arm_evaluator, fine_tune_budget, log) for family in FAMILIES}
    ours = {family: _ours(*policies[family], arm_evaluator, fine_tune_budget, log) for family in FAMILIES}
    study = {"scale": scale.__dict__, "families": families, "fine_tune": tuned, "ours": ours,
             "ours_options": ARM_OURS_OPTIONS, "wall_s": time.perf_counter() - started,
             "arm": "KUKA LBR iiwa 14 R820 (pybullet_data kuka_iiwa/model.urdf) within its specified joint limits"}
    out.mkdir(parents=True, exist_ok=True)
    (out / ARM_FILE).write_text(json.dumps(study))
    return study


def _fine_tune(variants, weights, evaluator: Evaluator, budget: int, log) -> dict:
    """CMA-ES on the arm from each policy that fails there (direct, ``s_init="own"``), ``budget`` rollouts
    in all (the first check of every policy included); the rollouts at which 90% of the family's tasks
    first succeeded."""
    start = evaluator.evaluate([RolloutJob(v, w) for v, w in zip(variants, weights)])
    succeeded = np.array([bool(r.success) for r in start])
    failing = np.flatnonzero(~succeeded)
    curve = [(len(start), float(succeeded.mean()))]
    result = None
    if len(failing) and budget > len(start):
        result = refine_own_policies([variants[i] for i in failing], np.asarray(weights)[failing], evaluator,
                                     budget - len(start))
        curve += [(len(start) + p.rollouts_used, (succeeded.sum() + sum(p.task_success)) / len(variants))
                  for p in result.history]
    first = next((r for r, share in curve if share >= 0.9), None)
    final = curve[-1][1]
    if log:
        log(f"arm: {variants[0].family}: fine-tuning the {len(failing)} of {len(variants)} policies that fail on the "
            f"arm: success {succeeded.mean():.0%} -> {final:.0%} in {curve[-1][0]} rollouts (90% at {first})")
    return {"start_success": float(succeeded.mean()), "success": float(final), "rollouts": int(curve[-1][0]),
            "first_90_at": first, "curve": curve, "refined": len(failing), "sigma_w": CLONE_REFINE_SIGMA}


def _ours(variants, weights, skills, evaluator: Evaluator, budget: int, log) -> dict:
    """Shaped (ours, ``ARM_OURS_OPTIONS``) on the arm over the family's tasks from their own policies, ``budget``
    rollouts in all (its first generation is the check of every policy); the rollouts at which 90% of the tasks
    first succeeded, at a generation's end."""
    run = new_run(FINE_TUNE, list(variants), skills, np.asarray(weights), budget=budget, seed=0,
                  **ARM_OURS_OPTIONS).run(evaluator)
    curve = [(p.rollouts_used, float(np.mean(p.task_success))) for p in run.history]
    first = first_at(run.history)
    if log:
        log(f"arm: {variants[0].family}: ours from the {len(variants)} policies: success {curve[0][1]:.0%} -> "
            f"{run.success_rate:.0%} in {run.rollouts_used} rollouts (90% at {first})")
    return {"start_success": curve[0][1], "success": run.success_rate, "rollouts": int(run.rollouts_used),
            "first_90_at": first, "curve": curve}
