"""Source policies and their latent skills, cached on disk: imitation fits (RBF+PD) and clones (competitors).

The paper learns its sources "with supervised demonstration followed by MTL RL refinement"
(Sec. 4.2). Here: the imitation fits of computed demonstrations
(:mod:`tbtl_learner.core.demonstrations`) of a family's first source variants
(:func:`imitation_sources`), then refined by constructive multi-task learning of their Tucker
factors (Sec. 3.3, Eq. 5; :func:`refined_sources`), factorised into latent skills (Algorithm 1) in
search units with ranks set by the rank rule (:func:`~tbtl_learner.core.latent_skills.choose_ranks`).
The competitors' sources (Sec. 4.3) are behavioural clones of the imitation fits
(:mod:`tbtl_learner.core.cloning`), refined by RL in their own class (:func:`refined_clones`).

A cache file carries a fingerprint of everything its policies depend on: the family, the policy
class, the physics configuration, the rank and count, and the code of every pure-core module
(world, families, costs, episodes, network and basis, policy classes, rollouts, demonstrations,
cloning, factorisation). A file whose fingerprint differs is rebuilt, never reused.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tbtl_learner.core.artifacts import load_latent_skills, save_latent_skills
from tbtl_learner.core.cloning import clone_policy
from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.evaluation import Evaluator, RolloutJob
from tbtl_learner.core.latent_skills import LatentSkills, latent_skills_by_rule
from tbtl_learner.core.methods import new_run
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.physics import PhysicsConfig
from tbtl_sim.core.tasks import family, source_variants
from tbtl_sim.core.worlds import make_world

SOURCE_RANK = 8  # K of the sources' latent skills
CLONE_REFINE_SIGMA = 0.2  # sigma0 of the RL refinement of clones (row-scale units): a local search around each clone


def core_source_files() -> list[Path]:
    """Every module of the three pure cores (tbtl_sim.core, tbtl_policy.core, tbtl_learner.core)."""
    import tbtl_learner.core
    import tbtl_policy.core
    import tbtl_sim.core

    return sorted(p for package in (tbtl_sim.core, tbtl_policy.core, tbtl_learner.core)
                  for p in Path(package.__file__).parent.glob("*.py"))


def source_fingerprint(family_name: str, policy: str = "rbf_pd", config: PhysicsConfig | None = None,
                       **options) -> str:
    """A digest of what cached sources of ``family_name`` and class ``policy`` depend on (module docstring)."""
    digest = hashlib.sha1(repr((family(family_name), policy, config or PhysicsConfig(), sorted(options.items())))
                          .encode())
    for path in core_source_files():
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cached(path: Path | None, fingerprint: str, log: Callable[[str], None] | None) -> LatentSkills | None:
    if path is None or not path.exists():
        return None
    skills = load_latent_skills(path)
    if skills.metadata.get("fingerprint") == fingerprint:
        return skills
    if log is not None:
        log(f"{path}: made by other code or settings; rebuilding it")
    return None


def imitation_sources(family_name: str, count: int = 16, rank: int = SOURCE_RANK, cache: str | Path | None = None,
                      config: PhysicsConfig | None = None, log: Callable[[str], None] | None = None) -> LatentSkills:
    """Latent skills of the imitation-fitted policies of ``family_name``'s first ``count`` source variants,
    in the world of ``config``; loaded from ``cache/{family}_imitation_{count}.npz`` when its fingerprint fits."""
    path = Path(cache) / f"{family_name}_imitation_{count}.npz" if cache else None
    fingerprint = source_fingerprint(family_name, "rbf_pd", config, count=count, rank=rank)
    cached = _cached(path, fingerprint, log)
    if cached is not None:
        return cached
    variants = source_variants(family_name, count)
    with make_world(config) as world:
        weights = [imitation_policy(v, world, seed=i) for i, v in enumerate(variants)]
    skills = latent_skills_by_rule(weights, rank, policy_class("rbf_pd").row_scales, metadata={
        "families": [family_name], "policy": "rbf_pd", "source": "imitation of computed demonstrations",
        "fingerprint": fingerprint, "source_parameters": [v.named() for v in variants]})
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def refined_sources(family_name: str, imitation: LatentSkills, evaluator: Evaluator, budget: int,
                    cache: str | Path | None = None, rank: int = SOURCE_RANK, seed: int = 0,
                    config: PhysicsConfig | None = None, log: Callable[[str], None] | None = None) -> LatentSkills:
    """The imitation sources refined by constructive MTL (Sec. 3.3): the factors of ``imitation`` (its
    ranks set by the rank rule on the imitation fits) searched for ``budget`` rollouts by CMA-ES on
    G, U1, U2, U3 (Eq. 5, L1 on U3, L2 on the rest; method ``mtl``) over the
    sources' own tasks. Each source keeps its best MTL rollout where that is cheaper than its imitation
    fit and does not fail a task the fit solved, else the fit (rolled out once, counted in the spend).
    The refined policies are factorised again with the rank rule's ranks for them. The metadata says
    what was spent and each stage's success and cost."""
    count = len(imitation.source_weights)
    path = Path(cache) / f"{family_name}_refined_{count}.npz" if cache else None
    fingerprint = source_fingerprint(family_name, "rbf_pd", config, count=count, rank=rank, budget=budget, seed=seed,
                                     imitation=imitation.metadata.get("fingerprint", ""))
    cached = _cached(path, fingerprint, log)
    if cached is not None:
        return cached
    pc = policy_class("rbf_pd")
    variants = source_variants(family_name, count)
    imitation_weights = np.asarray(imitation.source_weights, dtype=float)
    before = evaluator.evaluate([RolloutJob(v, w) for v, w in zip(variants, imitation_weights)])
    learner = new_run("mtl", variants, imitation, budget=budget, seed=seed)

    def progress(p) -> None:
        if log is not None and (p.generation % 5 == 0 or learner.finished):
            log(f"  [{family_name} sources, MTL] gen {p.generation} rollouts {p.rollouts_used}/{budget} "
                f"mean {p.mean_cost:.1f} success {p.success_rate:.0%}")

    result = learner.run(evaluator, on_progress=progress)
    before_costs = np.array([r.cost if np.isfinite(r.cost) and not r.fault else np.inf for r in before])
    before_success = np.array([bool(r.success) for r in before])
    improved = (result.costs < before_costs) & (result.success | ~before_success)  # cheaper, and no new failure
    weights = np.where(improved[:, None, None], result.weights, imitation_weights)
    success = np.where(improved, result.success, before_success)
    skills = latent_skills_by_rule(weights, rank, pc.row_scales, seed, metadata={
        "families": [family_name], "policy": "rbf_pd", "fingerprint": fingerprint,
        "source": "imitation of computed demonstrations, refined by constructive MTL (Sec. 3.3)",
        "source_parameters": [v.named() for v in variants],
        "refinement": {"rollouts": int(result.rollouts_used + len(before)), "mtl_ranks": imitation.metadata.get("ranks"),
                       "improved_sources": int(improved.sum()),
                       "imitation_success": float(np.mean(before_success)),
                       "imitation_mean_cost": float(np.mean(before_costs)),
                       "refined_success": float(np.mean(success)),
                       "refined_mean_cost": float(np.mean(np.where(improved, result.costs, before_costs)))}})
    if log is not None:
        r = skills.metadata["refinement"]
        log(f"{family_name} sources refined by MTL in {r['rollouts']} rollouts: success {r['imitation_success']:.0%} -> "
            f"{r['refined_success']:.0%}, mean cost {r['imitation_mean_cost']:.1f} -> {r['refined_mean_cost']:.1f} "
            f"({r['improved_sources']} of {count} improved); ranks {skills.metadata['ranks']}")
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def cloned_sources(family_name: str, policy: str, rbf_pd: LatentSkills, cache: str | Path | None = None,
                   fcnn_evaluations: int = 6000, config: PhysicsConfig | None = None,
                   log: Callable[[str], None] | None = None) -> LatentSkills:
    """Source policies of class ``policy`` cloned from the RBF+PD sources' behaviour (Sec. 4.3)."""
    count = len(rbf_pd.source_weights)
    path = Path(cache) / f"{family_name}_{policy}_{count}.npz" if cache else None
    fingerprint = source_fingerprint(family_name, policy, config, count=count, fcnn_evaluations=fcnn_evaluations)
    cached = _cached(path, fingerprint, log)
    if cached is not None:
        return cached
    variants = source_variants(family_name, count)
    rollout = InProcessRollout(config)
    try:
        weights = [clone_policy(policy, rollout, v, w, seed=i, fcnn_evaluations=fcnn_evaluations)
                   for i, (v, w) in enumerate(zip(variants, rbf_pd.source_weights))]
    finally:
        rollout.close()
    skills = latent_skills_by_rule(weights, SOURCE_RANK, policy_class(policy).row_scales, metadata={
        "families": [family_name], "policy": policy, "source": "behavioural clones of the RBF+PD sources",
        "fingerprint": fingerprint, "source_parameters": [v.named() for v in variants]})
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def refine_own_policies(variants, weights: np.ndarray, evaluator: Evaluator, budget: int, seed: int = 0,
                        policy: str = "rbf_pd"):
    """CMA-ES on the full W of each variant from its own policy ``weights[i]`` (method ``direct``,
    ``s_init="own"``, sigma0 ``CLONE_REFINE_SIGMA``: a local search around policies near their
    task's solution), ``budget`` rollouts in all; the ``LearnResult``."""
    own = LatentSkills(np.zeros((1, 1, 1)), np.zeros((len(weights), 1)), np.asarray(weights))  # direct reads only these
    return new_run("direct", list(variants), own, policy=policy, budget=budget, seed=seed, s_init="own",
                   sigma_w=CLONE_REFINE_SIGMA).run(evaluator)


def refined_clones(family_name: str, policy: str, clones: LatentSkills, evaluator: Evaluator, target_success: float,
                   cap: int, round_budget: int, cache: str | Path | None = None, seed: int = 0,
                   config: PhysicsConfig | None = None, log: Callable[[str], None] | None = None) -> LatentSkills:
    """A competitor's clones refined by RL in their own class until ``target_success`` of them succeed on
    their own source tasks, or until each still-failing source has had ``cap`` rollouts (the cap: say so).

    Rounds: CMA-ES on the full W of every still-failing source, from its current policy
    (method ``direct``, ``s_init="own"``, sigma0 ``CLONE_REFINE_SIGMA``: the clones
    are near their task's solution), ``round_budget`` rollouts per source. A
    source takes a round's best policy where that is cheaper and fails no task it solved (as
    :func:`refined_sources`). The metadata says what was spent, the rounds, each stage's success and
    whether the cap was hit."""
    count = len(clones.source_weights)
    path = Path(cache) / f"{family_name}_{policy}_refined_{count}.npz" if cache else None
    fingerprint = source_fingerprint(family_name, policy, config, count=count, target=round(float(target_success), 6),
                                     cap=cap, round_budget=round_budget, seed=seed, sigma=CLONE_REFINE_SIGMA,
                                     clones=clones.metadata.get("fingerprint", ""))
    cached = _cached(path, fingerprint, log)
    if cached is not None:
        return cached
    variants = source_variants(family_name, count)
    weights = np.array(clones.source_weights, dtype=float)
    first = evaluator.evaluate([RolloutJob(v, w, policy) for v, w in zip(variants, weights)])
    costs = np.array([r.cost if np.isfinite(r.cost) and not r.fault else np.inf for r in first])
    success = np.array([bool(r.success) for r in first])
    clone_success, clone_cost, spent, rounds = float(success.mean()), float(np.mean(costs)), len(first), 0
    while success.mean() < target_success and (rounds + 1) * round_budget <= cap:
        failing = np.flatnonzero(~success)
        result = refine_own_policies([variants[i] for i in failing], weights[failing], evaluator,
                                     round_budget * len(failing), seed + rounds, policy)
        better = (result.costs < costs[failing]) & (result.success | ~success[failing])
        weights[failing[better]] = result.weights[better]
        costs[failing[better]] = result.costs[better]
        success[failing[better]] = result.success[better]
        spent += result.rollouts_used
        rounds += 1
        if log is not None:
            log(f"  [{family_name} {policy} sources, RL round {rounds}] {len(failing)} refined, "
                f"{result.rollouts_used} rollouts: success {success.mean():.0%} (goal {target_success:.0%})")
    skills = latent_skills_by_rule(weights, SOURCE_RANK, policy_class(policy).row_scales, seed, metadata={
        **clones.metadata, "fingerprint": fingerprint,
        "source": f"{clones.metadata.get('source', 'clones')}, refined by RL (direct CMA-ES) in their own class",
        "clone_refinement": {"rollouts": int(spent), "rounds": rounds, "round_budget": round_budget, "cap": cap,
                             "target_success": float(target_success), "clone_success": clone_success,
                             "clone_mean_cost": clone_cost, "refined_success": float(success.mean()),
                             "refined_mean_cost": float(np.mean(costs)),
                             "cap_hit": bool(success.mean() < target_success)}})
    if log is not None:
        r = skills.metadata["clone_refinement"]
        log(f"{family_name} {policy} sources refined by RL in {r['rollouts']} rollouts ({rounds} rounds): success "
            f"{clone_success:.0%} -> {r['refined_success']:.0%}" + (" (cap hit)" if r["cap_hit"] else ""))
    if path is not None:
        save_latent_skills(skills, path)
    return skills


def source_success(family_name: str, skills: LatentSkills, policy: str, config: PhysicsConfig | None = None) -> float:
    """Share of the source policies that succeed on their own source task."""
    rollout = InProcessRollout(config)
    try:
        variants = source_variants(family_name, len(skills.source_weights))
        return float(np.mean([rollout(v, w, policy=policy).result.success
                              for v, w in zip(variants, skills.source_weights)]))
    finally:
        rollout.close()
