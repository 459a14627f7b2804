"""Source policies and their latent skills, cached on disk: imitation fits (RBF+PD) and clones (competitors).

The paper learns its sources "with supervised demonstration" (Sec. 4.2); here they are the
imitation fits of computed demonstrations (:mod:`tbtl_learner.core.demonstrations`) of a family's
first source variants, factorised into latent skills (Algorithm 1). The competitors' sources
(Sec. 4.3) are behavioural clones of those (:mod:`tbtl_learner.core.cloning`).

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
from tbtl_learner.core.latent_skills import LatentSkills, extract_latent_skills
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
    skills = extract_latent_skills(weights, rank, metadata={
        "families": [family_name], "policy": "rbf_pd", "source": "imitation of computed demonstrations",
        "fingerprint": fingerprint, "source_parameters": [v.named() for v in variants]})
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
    skills = extract_latent_skills(weights, SOURCE_RANK, metadata={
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
