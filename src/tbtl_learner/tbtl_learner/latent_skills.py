"""Latent skills: Tucker factorisation of a stack of policies (paper Secs. 3.2-3.3), artifacts.

P task policies W_p (D x A) stack to ``W`` in R^{D x A x P}. Its Tucker factorisation
``W = G x1 U1 x2 U2 x3 U3`` (Eq. 5) is computed with tensorly (HOOI initialised by HOSVD, Eq. 6).
Note tensorly's convention: ``U_n`` is ``D_n x K_n`` (the paper writes its transpose), so task p's
row of task-specific knowledge is ``U3[p]``. The latent skills are ``L = G x1 U1 x2 U2`` in
R^{D x A x K} and a task's policy is ``W = L x3 s`` for task weights ``s`` in R^K.

Artifacts are ``.npz`` files with the arrays and a JSON ``metadata`` entry (families, task
parameters, D, A, K, ranks, regularisers, seed, code version), written atomically.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tensorly as tl
from tensorly.decomposition import tucker

FORMAT_VERSION = 1


def code_version() -> str:
    """The package version and, when run from a git checkout, the commit."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                                timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return "0.1.0" + (f"+{commit}" if commit else "")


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
            "code_version": code_version(), "format_version": FORMAT_VERSION}
    meta.update(metadata or {})
    return LatentSkills(factors.latent_skills(), factors.task_weights(), np.moveaxis(w, -1, 0), meta)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a crash never leaves a partial file (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save_npz(path: str | Path, metadata: dict, **arrays: np.ndarray) -> Path:
    buffer = io.BytesIO()
    np.savez(buffer, metadata=np.array(json.dumps(metadata)), **arrays)
    atomic_write_bytes(path, buffer.getvalue())
    return Path(path)


def load_npz(path: str | Path, kind: str) -> tuple[dict, dict]:
    """(metadata, arrays) of a tbtl artifact of ``kind``; ``ValueError`` saying what is wrong."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise ValueError(f"no artifact at {path}") from None
    except Exception as error:  # noqa: BLE001 - zip/npz errors of many kinds
        raise ValueError(f"{path} is not a readable .npz artifact: {error}") from None
    if "metadata" not in arrays:
        raise ValueError(f"{path} has no metadata entry; not a tbtl artifact")
    try:
        metadata = json.loads(str(arrays.pop("metadata")))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: metadata is not valid JSON ({error})") from None
    if metadata.get("kind") != kind:
        raise ValueError(f"{path} holds a {metadata.get('kind')!r} artifact, expected {kind!r}")
    return metadata, arrays


def save_latent_skills(skills: LatentSkills, path: str | Path) -> Path:
    return save_npz(path, {**skills.metadata, "kind": "latent_skills"}, latent=skills.latent,
                    source_task_weights=skills.source_task_weights, source_weights=skills.source_weights)


def load_latent_skills(path: str | Path) -> LatentSkills:
    metadata, arrays = load_npz(path, "latent_skills")
    try:
        latent, s, w = arrays["latent"], arrays["source_task_weights"], arrays["source_weights"]
    except KeyError as error:
        raise ValueError(f"{path}: missing array {error}") from None
    if latent.ndim != 3 or s.shape != (w.shape[0], latent.shape[2]) or w.shape[1:] != latent.shape[:2]:
        raise ValueError(f"{path}: inconsistent shapes latent {latent.shape}, task weights {s.shape}, "
                         f"source weights {w.shape}")
    if not (np.isfinite(latent).all() and np.isfinite(s).all() and np.isfinite(w).all()):
        raise ValueError(f"{path}: non-finite values in the latent skills")
    return LatentSkills(latent, s, w, metadata)


def save_policies(path: str | Path, weights: np.ndarray, metadata: dict) -> Path:
    """Learned policies (T x D x A) with metadata (families, task parameters, costs, ...)."""
    return save_npz(path, {**metadata, "kind": "policies"}, weights=np.asarray(weights, dtype=float))


def load_policies(path: str | Path) -> tuple[np.ndarray, dict]:
    metadata, arrays = load_npz(path, "policies")
    w = arrays.get("weights")
    if w is None or w.ndim != 3 or not np.isfinite(w).all():
        raise ValueError(f"{path}: 'weights' must be a finite T x D x A array")
    return w, metadata
