"""Artifacts: ``.npz`` files with arrays and a JSON ``metadata`` entry, written atomically.

Four kinds: ``latent_skills`` (L, the sources' task weights U3 and their policies, with families,
task parameters, D, A, K, ranks, seed and code version), ``policies`` (learned policies
T x D x A with their metadata), ``contextual_weights`` (a family's regression W(c),
:mod:`tbtl_learner.core.contextual`) and ``skill_library`` (the lifelong library at one version,
:mod:`tbtl_learner.core.library`). Loading checks kind, shapes and finiteness and raises
``ValueError`` saying what is wrong.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from tbtl_learner.core.contextual import REGRESSIONS, ContextualWeights
from tbtl_learner.core.latent_skills import LatentSkills, TuckerFactors
from tbtl_learner.core.library import SkillLibrary, empty_library

FORMAT_VERSION = 1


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
    np.savez(buffer, metadata=np.array(json.dumps({**metadata, "format_version": FORMAT_VERSION})), **arrays)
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


def save_contextual(weights: ContextualWeights, path: str | Path) -> Path:
    return save_npz(path, {"kind": "contextual_weights", "family": weights.family, "regression": weights.regression,
                           "ridge": weights.ridge, "length_scale": weights.length_scale, "policy": weights.policy,
                           "selection": weights.selection},
                    parameters=weights.parameters, search_weights=weights.search_weights,
                    **({} if weights.neighbours is None else {"neighbours": weights.neighbours}))


def load_contextual(path: str | Path) -> ContextualWeights:
    metadata, arrays = load_npz(path, "contextual_weights")
    c, y = arrays.get("parameters"), arrays.get("search_weights")
    if c is None or y is None or c.ndim != 2 or y.ndim != 2 or len(c) != len(y) or not (
            np.isfinite(c).all() and np.isfinite(y).all()):
        raise ValueError(f"{path}: 'parameters' (P x n) and 'search_weights' (P x m) must be finite and match")
    if metadata.get("regression") not in REGRESSIONS:
        raise ValueError(f"{path}: unknown regression {metadata.get('regression')!r}")
    neighbours = arrays.get("neighbours")  # absent in files written before fine-tuning took several starts
    if neighbours is not None and (neighbours.ndim != 3 or neighbours.shape[1:] != y.shape or not np.array_equal(
            neighbours[0], y) or not np.isfinite(neighbours).all()):
        raise ValueError(f"{path}: 'neighbours' must be finite S x P x m policy sets, 'search_weights' the first")
    return ContextualWeights(metadata["family"], metadata["regression"], c, y, float(metadata["ridge"]),
                             float(metadata["length_scale"]), metadata.get("policy", "rbf_pd"),
                             metadata.get("selection", {}), neighbours)


def save_library(library: SkillLibrary, path: str | Path) -> Path:
    """The library at its version (an empty one has no factors)."""
    factors = {} if library.factors is None else {
        "core": library.factors.core, "u1": library.factors.factors[0], "u2": library.factors.factors[1],
        "u3": library.factors.factors[2]}
    return save_npz(path, {"kind": "skill_library", "version": library.version, "families": library.families,
                           "parameters": library.parameters, "history": library.history, "policy": library.policy},
                    policies=library.policies, **factors)


def load_library(path: str | Path, missing_ok: bool = False) -> SkillLibrary:
    """The library saved at ``path`` (``missing_ok``: an empty library where there is no file yet)."""
    if missing_ok and not Path(path).exists():
        return empty_library()
    metadata, arrays = load_npz(path, "skill_library")
    policies = arrays.get("policies")
    families = metadata.get("families", [])
    if policies is None or policies.ndim != 3 or len(policies) != len(families) or not np.isfinite(policies).all():
        raise ValueError(f"{path}: 'policies' must be a finite P x D x A array, one per task of 'families'")
    factors = None
    if families:
        try:
            factors = TuckerFactors(arrays["core"], [arrays["u1"], arrays["u2"], arrays["u3"]])
        except KeyError as error:
            raise ValueError(f"{path}: missing factor {error}") from None
        if factors.tensor().shape != (*policies.shape[1:], len(policies)):
            raise ValueError(f"{path}: the factors do not multiply out to the {len(policies)} policies' shape")
    return SkillLibrary(policies, list(families), [list(p) for p in metadata.get("parameters", [])], factors,
                        int(metadata["version"]), list(metadata.get("history", [])), metadata.get("policy", "rbf_pd"))
