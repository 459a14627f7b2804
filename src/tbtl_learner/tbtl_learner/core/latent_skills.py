"""Latent skills: Tucker factorisation of a stack of policies (paper Secs. 3.2-3.3), artifacts.

P task policies W_p (D x A) stack to ``W`` in R^{D x A x P}. Its Tucker factorisation
``W = G x1 U1 x2 U2 x3 U3`` (Eq. 5) is computed with tensorly (HOOI initialised by HOSVD, Eq. 6).
Note tensorly's convention: ``U_n`` is ``D_n x K_n`` (the paper writes its transpose), so task p's
row of task-specific knowledge is ``U3[p]``. The latent skills are ``L = G x1 U1 x2 U2`` in
R^{D x A x K} and a task's policy is ``W = L x3 s`` for task weights ``s`` in R^K.

Saving and loading them is :mod:`tbtl_learner.core.artifacts`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import tensorly as tl
from tensorly.decomposition import tucker

from tbtl_learner.core import __version__


def stack_policies(weights: list[np.ndarray] | np.ndarray) -> np.ndarray:
    """Policies W_p (D x A each) as the tensor W (D x A x P)."""
    w = np.asarray(weights, dtype=float)
    if w.ndim != 3:
        raise ValueError(f"expected P policies of shape (D, A), got an array of shape {w.shape}")
    return np.moveaxis(w, 0, -1)


@dataclass
class TuckerFactors:
    """G (K1 x K2 x K3) and U1 (D x K1), U2 (A x K2), U3 (P x K3)."""

    core: np.ndarray
    factors: list[np.ndarray]

    def tensor(self) -> np.ndarray:
        """Eq. (5): the D x A x P tensor the factors multiply out to."""
        return tl.tucker_to_tensor((self.core, self.factors))

    def latent_skills(self) -> np.ndarray:
        """L = G x1 U1 x2 U2 (D x A x K)."""
        return tl.tenalg.multi_mode_dot(self.core, self.factors[:2], modes=[0, 1])

    def task_weights(self) -> np.ndarray:
        """s_p = U3[p], one row per source task (P x K)."""
        return self.factors[2]


def factorise(weights_tensor: np.ndarray, ranks: tuple[int, int, int], seed: int = 0) -> TuckerFactors:
    """Tucker factorisation of W (D x A x P) with ranks (K1, K2, K3) (tensorly; HOSVD initialisation)."""
    w = np.asarray(weights_tensor, dtype=float)
    if w.ndim != 3:
        raise ValueError(f"W must be a 3-way tensor (D x A x P), got shape {w.shape}")
    ranks = tuple(int(r) for r in ranks)
    if len(ranks) != 3 or any(r < 1 or r > n for r, n in zip(ranks, w.shape)):
        raise ValueError(f"ranks {ranks} must satisfy 1 <= K_n <= D_n for W of shape {w.shape}")
    core, factors = tucker(tl.tensor(w), rank=list(ranks), init="svd", random_state=seed)
    return TuckerFactors(np.asarray(core), [np.asarray(f) for f in factors])


def contract(latent: np.ndarray, task_weights: np.ndarray) -> np.ndarray:
    """W = L x3 s: a D x A policy from latent skills L (D x A x K) and task weights s (K,)."""
    latent = np.asarray(latent, dtype=float)
    s = np.asarray(task_weights, dtype=float)
    if latent.ndim != 3 or s.shape != (latent.shape[2],):
        raise ValueError(f"task weights of shape {s.shape} do not match latent skills of shape {latent.shape}")
    return np.tensordot(latent, s, axes=([2], [0]))


@dataclass
class LatentSkills:
    """A latent-skill tensor with where it came from."""

    latent: np.ndarray  # D x A x K
    source_task_weights: np.ndarray  # P x K (U3)
    source_weights: np.ndarray  # P x D x A, the policies factorised
    metadata: dict = field(default_factory=dict)

    @property
    def rank(self) -> int:
        return int(self.latent.shape[2])

    def describe(self) -> str:
        """A YAML summary."""
        m = self.metadata
        lines = [f"latent_shape: {list(self.latent.shape)}", f"source_tasks: {len(self.source_weights)}"]
        lines += [f"{k}: {json.dumps(v)}" for k, v in m.items() if k != "source_parameters"]
        if "source_parameters" in m:
            lines.append(f"source_parameters: {json.dumps(m['source_parameters'])}")
        return "\n".join(lines)


RANK_CANDIDATES = ((2, 2), (4, 2), (6, 2), (8, 2), (12, 2), (16, 2), (2, 1), (4, 1), (8, 1), (16, 1))
RANK_TOLERANCE = 0.05  # the rank rule's slack on the best held-out error


def _scaled(weights: np.ndarray, row_scales: np.ndarray | None) -> np.ndarray:
    """P x D x A policies in search units (each row divided by its scale), or as they are."""
    w = np.asarray(weights, dtype=float)
    return w if row_scales is None else w / np.asarray(row_scales, dtype=float)


def held_out_error(weights: np.ndarray, ranks: tuple[int, int, int], row_scales: np.ndarray | None = None,
                   seed: int = 0) -> float:
    """Leave-one-source-out error of Tucker ranks (K1, K2, K): each source in turn is left out, the
    others factorised, and the left-out policy fitted by the best task weights s (least squares,
    W ~ L x3 s); the RMS residual, in search units, averaged over the sources."""
    w = _scaled(weights, row_scales)
    errors = []
    for held in range(len(w)):
        rest = np.delete(w, held, axis=0)
        k1, k2, k = ranks
        d, a, p = rest.shape[1], rest.shape[2], len(rest)
        k = min(k, p)
        k2 = min(k2, a)
        factors = factorise(stack_policies(rest), (min(k1, d, k2 * k), k2, k), seed)  # K1 <= K2 K: no idle core rows
        basis = factors.latent_skills().reshape(-1, k)
        s, *_ = np.linalg.lstsq(basis, w[held].ravel(), rcond=None)
        errors.append(float(np.sqrt(np.mean((basis @ s - w[held].ravel()) ** 2))))
    return float(np.mean(errors))


def choose_ranks(weights: np.ndarray, rank: int, row_scales: np.ndarray | None = None,
                 candidates=RANK_CANDIDATES, tolerance: float = RANK_TOLERANCE, seed: int = 0) -> dict:
    """The rank rule (decided on the sources alone, never on targets): among ``candidates`` (K1, K2),
    the one with the fewest core-and-factor parameters (K1 D + K2 A + K1 K2 K) whose leave-one-source-out
    error (:func:`held_out_error`) is within ``tolerance`` (relative, plus 1e-6 absolute) of the best
    candidate's. K1 < D and K2 < A make Tensor share across features and actuators; at K1 = min(D, A K),
    K2 = A it spans Matrix's basis. Candidates with K1 K2 < K are skipped (the core's mode-3 rank, the
    number of independent latent skills, is at most K1 K2). Returns the ranks and each candidate's error."""
    w = np.asarray(weights, dtype=float)
    p, d, a = w.shape
    k = min(rank, p)
    table = {}
    for k1, k2 in candidates:
        key = (min(k1, d, min(k2, a) * k), min(k2, a))
        if key not in table and key[0] * key[1] >= k:  # K1 K2 < K would leave fewer than K independent skills
            table[key] = held_out_error(w, (*key, k), row_scales, seed)
    best = min(table.values())
    eligible = [key for key, e in table.items() if e <= best * (1.0 + tolerance) + 1e-6]
    k1, k2 = min(eligible, key=lambda r: (r[0] * d + r[1] * a + r[0] * r[1] * k, r))
    return {"ranks": [int(k1), int(k2), int(k)], "held_out_error": {f"{r[0]},{r[1]}": e for r, e in table.items()}}


def extract_latent_skills(weights: list[np.ndarray] | np.ndarray, rank: int = 8, ranks: tuple[int, int] | None = None,
                          seed: int = 0, metadata: dict | None = None,
                          row_scales: np.ndarray | None = None) -> LatentSkills:
    """Factorise P learned policies and keep L = G x1 U1 x2 U2 (Algorithm 1, 'task-agnostic knowledge').

    With ``row_scales`` (D x 1) the factorisation is of the policies in search units (W / row_scales),
    and L is scaled back: a kp of 400 1/s^2 then weighs as 4 units, not 4000 times a 0.1 m centre."""
    w = stack_policies(_scaled(weights, row_scales))
    d, a, p = w.shape
    k = min(rank, p)
    # Full ranks in modes 1 and 2 by default; mode 1 cannot exceed A * K (the rank of its unfolding).
    k1, k2 = ranks if ranks is not None else (min(d, a * k), a)
    factors = factorise(w, (k1, k2, k), seed)
    latent = factors.latent_skills()
    if row_scales is not None:
        latent = latent * np.asarray(row_scales, dtype=float)[:, :, None]
    meta = {"D": d, "A": a, "K": int(k), "ranks": [int(k1), int(k2), int(k)], "seed": seed,
            "row_scaled": row_scales is not None, "code_version": __version__}
    meta.update(metadata or {})
    return LatentSkills(latent, factors.task_weights(), np.asarray(weights, dtype=float), meta)


def latent_skills_by_rule(weights: list[np.ndarray] | np.ndarray, rank: int, row_scales: np.ndarray, seed: int = 0,
                          metadata: dict | None = None) -> LatentSkills:
    """:func:`extract_latent_skills` in search units with the ranks :func:`choose_ranks` sets on these
    policies (their held-out errors go in the metadata as ``rank_rule``). Fewer than 3 policies leave
    nothing to hold out: full ranks then, and the metadata says so."""
    w = np.asarray(weights, dtype=float)
    if len(w) < 3:
        rule = {"ranks": None, "held_out_error": {}, "note": "fewer than 3 policies: full ranks"}
        return extract_latent_skills(w, rank, None, seed, {"rank_rule": rule, **(metadata or {})}, row_scales)
    rule = choose_ranks(w, rank, row_scales, seed=seed)
    return extract_latent_skills(w, rank, tuple(rule["ranks"][:2]), seed, {"rank_rule": rule, **(metadata or {})},
                                 row_scales)


def span_angle_to_matrix(skills: LatentSkills, row_scales: np.ndarray) -> float:
    """Degrees: the largest principal angle between the span of the latent skills and that of Matrix's
    basis (the top-K left singular vectors of the sources' DA x P matrix), both in search units; 0 means
    Tensor starts in Matrix's subspace."""
    scales = np.asarray(row_scales, dtype=float)
    k = skills.latent.shape[2]
    w = np.asarray(skills.source_weights, dtype=float) / scales
    u = np.linalg.svd(w.reshape(len(w), -1).T, full_matrices=False)[0][:, :k]
    q = np.linalg.qr((skills.latent / scales[:, :, None]).reshape(-1, k))[0]
    cosines = np.linalg.svd(q.T @ u, compute_uv=False)
    return float(np.degrees(np.arccos(np.clip(cosines.min(), -1.0, 1.0))))
