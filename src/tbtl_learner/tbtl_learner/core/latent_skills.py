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


def extract_latent_skills(weights: list[np.ndarray] | np.ndarray, rank: int = 8, ranks: tuple[int, int] | None = None,
                          seed: int = 0, metadata: dict | None = None) -> LatentSkills:
    """Factorise P learned policies and keep L = G x1 U1 x2 U2 (Algorithm 1, 'task-agnostic knowledge')."""
    w = stack_policies(weights)
    d, a, p = w.shape
    k = min(rank, p)
    # Full ranks in modes 1 and 2 by default; mode 1 cannot exceed A * K (the rank of its unfolding).
    k1, k2 = ranks if ranks is not None else (min(d, a * k), a)
    factors = factorise(w, (k1, k2, k), seed)
    meta = {"D": d, "A": a, "K": int(k), "ranks": [int(k1), int(k2), int(k)], "seed": seed,
            "code_version": __version__}
    meta.update(metadata or {})
    return LatentSkills(factors.latent_skills(), factors.task_weights(), np.moveaxis(w, -1, 0), meta)
