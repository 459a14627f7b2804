"""Source policies and their latent skills, cached on disk: imitation fits (RBF+PD) and clones (competitors).

The paper learns its sources "with supervised demonstration followed by MTL RL refinement"
(Sec. 4.2). Here: the imitation fits of computed demonstrations
(:mod:`tbtl_learner.core.demonstrations`) of a family's first source variants
(:func:`imitation_sources`), then refined by constructive multi-task learning of their Tucker
factors (Sec. 3.3, Eq. 5; :func:`refined_sources`), factorised into latent skills (Algorithm 1) in
search units with ranks set by the rank rule (:func:`~tbtl_learner.core.latent_skills.choose_ranks`).
The competitors' sources (Sec. 4.3) are behavioural clones of the imitation fits
(:mod:`tbtl_learner.core.cloning`).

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
from tbtl_learner.core.learning import LearnConfig, TransferLearner
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.physics import ArmWorld, PhysicsConfig
from tbtl_sim.core.tasks import family, source_variants

SOURCE_RANK = 8  # K of the sources' latent skills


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
    with ArmWorld(config) as world:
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
    G, U1, U2, U3 (Eq. 5, L1 on U3, L2 on the rest; ``TransferLearner`` method ``mtl``) over the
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
    learner = TransferLearner(variants, LearnConfig(method="mtl", budget=budget, seed=seed), imitation)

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


def source_success(family_name: str, skills: LatentSkills, policy: str, config: PhysicsConfig | None = None) -> float:
    """Share of the source policies that succeed on their own source task."""
    rollout = InProcessRollout(config)
    try:
        variants = source_variants(family_name, len(skills.source_weights))
        return float(np.mean([rollout(v, w, policy=policy).result.success
                              for v, w in zip(variants, skills.source_weights)]))
    finally:
        rollout.close()
