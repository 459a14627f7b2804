"""The lifelong latent-skill library: every task the robot has learned, of any family, in one tensor.

The paper's future work is "lifelong MTL within and across task families". The library holds the
policies W_p (D x A) of every learned task p with its family and task parameters, and one Tucker
factorisation of them all, in search units (W / row_scales, as the sources' latent skills):
``W = G x1 U1 x2 U2 x3 U3`` (Eq. 5). Its latent skills ``L = G x1 U1 x2 U2`` are what a learner
transfers from (:meth:`SkillLibrary.latent_skills`: a :class:`LatentSkills` like a family's sources).

**Versions.** Each :func:`add_tasks` makes a new version (version 0 is empty) and records what was
added, the ranks, the fit and the HOOI iterations it took in ``history``.

**Incremental update.** Adding tasks does not factorise from nothing: HOOI (tensorly's ``tucker``)
starts from the previous factors. The new tasks' rows of U3 start as their task weights in the old
latent skills (least squares, W_new ~ L x3 s), U3 is re-orthonormalised, a factor whose rank grows
gains the leading directions of the residual (W minus its projection on the old factors) in that
mode, one whose rank shrinks keeps its leading columns, and the core starts as the projection of
the stacked policies on those factors. **Ranks**: K = min(P, ``LIBRARY_RANK``) latent skills; K1, K2
by the sources' rank rule (:func:`tbtl_learner.core.latent_skills.choose_ranks`) on the library's
policies, re-decided whenever a family new to the library arrives (within a family they stay).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import tensorly as tl
from tensorly.decomposition import tucker

from tbtl_learner.core.latent_skills import LatentSkills, TuckerFactors, choose_ranks, stack_policies
from tbtl_learner.core.policy_classes import policy_class
from tbtl_sim.core.tasks import TaskVariant

LIBRARY_RANK = 16  # K, latent skills of the library (at most the number of tasks)
HOOI_TOLERANCE = 1e-6  # tensorly's relative change of the reconstruction error at which HOOI stops
HOOI_MAX_ITERATIONS = 500


@dataclass
class SkillLibrary:
    """The library at one version (module docstring). Arrays in search units of ``policy``."""

    policies: np.ndarray  # P x D x A, as learned (not scaled)
    families: list[str] = field(default_factory=list)  # family of each task
    parameters: list[list[float]] = field(default_factory=list)  # task parameters of each task (SI units)
    factors: TuckerFactors | None = None  # of the P policies in search units; None while empty
    version: int = 0
    history: list[dict] = field(default_factory=list)  # one entry per version after 0
    policy: str = "rbf_pd"

    @property
    def task_count(self) -> int:
        return len(self.families)

    @property
    def ranks(self) -> list[int]:
        return [] if self.factors is None else [int(r) for r in self.factors.core.shape]

    def variants(self) -> list[TaskVariant]:
        return [TaskVariant(f, tuple(p)) for f, p in zip(self.families, self.parameters)]

    def fit_error(self) -> float:
        """Relative error of the factorisation: |W - G x1 U1 x2 U2 x3 U3| / |W| (search units)."""
        w = self._search_tensor(self.policies)
        return float(np.linalg.norm(w - self.factors.tensor()) / np.linalg.norm(w))

    def latent_skills(self, families: tuple[str, ...] | None = None) -> LatentSkills:
        """The library as a learner's sources: L (scaled back to W units), U3 and the policies; with
        ``families``, only those tasks' rows (the factorisation stays the whole library's)."""
        if self.factors is None:
            raise ValueError("the library is empty: add learned tasks first")
        keep = [p for p, f in enumerate(self.families) if families is None or f in families]
        if not keep:
            raise ValueError(f"the library holds no task of {list(families)}; it holds {sorted(set(self.families))}")
        scales = policy_class(self.policy).row_scales
        latent = self.factors.latent_skills() * scales[:, :, None]
        return LatentSkills(latent, self.factors.task_weights()[keep], self.policies[keep], {
            "families": sorted({self.families[p] for p in keep}), "library_version": self.version,
            "ranks": self.ranks, "tasks": len(keep), "row_scaled": True,
            "source_parameters": [dict(zip(v.spec.parameter_names, v.parameters)) for v in
                                  (self.variants()[p] for p in keep)]})

    def _search_tensor(self, policies: np.ndarray) -> np.ndarray:
        return stack_policies(np.asarray(policies, dtype=float) / policy_class(self.policy).row_scales)


def empty_library(policy: str = "rbf_pd") -> SkillLibrary:
    pc = policy_class(policy)
    return SkillLibrary(np.zeros((0, *pc.shape)), policy=policy)


def _resized(factor: np.ndarray, rank: int, residual_unfolding: np.ndarray) -> np.ndarray:
    """An orthonormal factor of ``rank`` columns: the old one's leading columns, then the leading left
    singular vectors of the residual's unfolding (orthogonalised against them)."""
    if factor.shape[1] >= rank:
        return factor[:, :rank]
    u = np.linalg.svd(residual_unfolding, full_matrices=False)[0]
    q = np.linalg.qr(np.hstack([factor, u]))[0]
    return q[:, :rank]


def _warm_start(w: np.ndarray, old: TuckerFactors, new_weights: np.ndarray, ranks: tuple[int, int, int]
                ) -> TuckerFactors:
    """Initial factors for HOOI on ``w`` (D x A x P, the old tasks first) from the old factorisation."""
    latent = old.latent_skills()  # D x A x K_old
    basis = latent.reshape(-1, latent.shape[2])
    s_new = np.linalg.lstsq(basis, new_weights.reshape(len(new_weights), -1).T, rcond=None)[0].T  # n x K_old
    u3 = np.linalg.qr(np.vstack([old.factors[2], s_new]))[0]
    factors = [old.factors[0], old.factors[1], u3]
    # Rotate each factor by the HOSVD of the projected core, so its columns come in order of energy
    # (the leading ones are kept when a rank shrinks).
    core = tl.tenalg.multi_mode_dot(w, [f.T for f in factors], modes=[0, 1, 2])
    factors = [f @ np.linalg.svd(tl.unfold(core, mode), full_matrices=False)[0] for mode, f in enumerate(factors)]
    projection = tl.tenalg.multi_mode_dot(w, [f @ f.T for f in factors], modes=[0, 1, 2])
    residual = w - projection
    factors = [_resized(f, r, tl.unfold(residual, mode)) for mode, (f, r) in enumerate(zip(factors, ranks))]
    core = tl.tenalg.multi_mode_dot(w, [f.T for f in factors], modes=[0, 1, 2])
    return TuckerFactors(core, factors)


def _hooi(w: np.ndarray, ranks: tuple[int, int, int], init: str | TuckerFactors) -> tuple[TuckerFactors, int]:
    """HOOI from ``init`` ("svd": HOSVD, or factors); the factors and the iterations it ran."""
    start = init if isinstance(init, str) else (tl.tensor(init.core), [tl.tensor(f) for f in init.factors])
    (core, factors), errors = tucker(tl.tensor(w), rank=list(ranks), init=start, n_iter_max=HOOI_MAX_ITERATIONS,
                                     tol=HOOI_TOLERANCE, return_errors=True, random_state=0)
    return TuckerFactors(np.asarray(core), [np.asarray(f) for f in factors]), len(errors)


def _aligned(new: TuckerFactors, old: TuckerFactors, old_tasks: int) -> TuckerFactors:
    """The same tensor with each factor whose rank did not change rotated (orthogonal Procrustes, the core
    counter-rotated) as close as it goes to the previous version's: the latent skills and the known tasks'
    task weights then move only as far as the new tasks make them (HOOI alone returns its own basis)."""
    core, factors = new.core, list(new.factors)
    for mode, (f, g) in enumerate(zip(factors, old.factors)):
        if f.shape[1] != g.shape[1]:
            continue
        overlap = f[:old_tasks] if mode == 2 else f
        a, _, bt = np.linalg.svd(overlap.T @ g)
        rotation = a @ bt
        factors[mode] = f @ rotation
        core = tl.tenalg.mode_dot(core, rotation.T, mode)
    return TuckerFactors(core, factors)


def add_tasks(library: SkillLibrary, variants: list[TaskVariant], weights: np.ndarray, note: str = "",
              from_scratch: bool = False) -> SkillLibrary:
    """The next version of ``library`` with ``variants``' learned policies ``weights`` (n x D x A) added,
    its factorisation updated from the previous one (``from_scratch``: HOSVD-initialised instead, to
    compare)."""
    pc = policy_class(library.policy)
    weights = np.asarray(weights, dtype=float)
    if weights.ndim != 3 or weights.shape[1:] != pc.shape or len(weights) != len(variants) or not len(variants):
        raise ValueError(f"need one {pc.shape} policy per task and at least one task; got weights of shape "
                         f"{weights.shape} for {len(variants)} tasks")
    if not np.isfinite(weights).all():
        raise ValueError("the policies to add hold non-finite values")
    policies = np.concatenate([library.policies, weights])
    families = library.families + [v.family for v in variants]
    w = library._search_tensor(policies)
    d, a, p = w.shape
    k = min(p, LIBRARY_RANK)
    new_family = bool({v.family for v in variants} - set(library.families))
    if library.factors is None or new_family or p < 3:
        rule = choose_ranks(policies, k, pc.row_scales) if p >= 3 else {"ranks": [min(d, a * k), a, k]}
        k1, k2 = rule["ranks"][:2]
    else:
        rule = None
        k1, k2 = library.ranks[:2]
    ranks = (min(k1, d, k2 * k), min(k2, a), k)
    if library.factors is None or from_scratch:
        factors, iterations = _hooi(w, ranks, "svd")
        start = "hosvd"
    else:
        new = np.asarray(weights) / pc.row_scales
        factors, iterations = _hooi(w, ranks, _warm_start(w, library.factors, new, ranks))
        start = "previous version"
    if library.factors is not None:
        factors = _aligned(factors, library.factors, library.task_count)
    entry = {"version": library.version + 1, "added": len(variants), "families_added": sorted({v.family for v in
                                                                                          variants}),
             "tasks": p, "ranks": list(ranks), "hooi_iterations": iterations, "start": start, "note": note}
    if rule is not None and "held_out_error" in rule:
        entry["rank_rule"] = rule
    out = SkillLibrary(policies, families, library.parameters + [list(map(float, v.parameters)) for v in variants],
                       factors, library.version + 1, library.history + [entry], library.policy)
    out.history[-1]["fit_error"] = out.fit_error()
    return out
