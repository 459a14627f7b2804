"""Tucker factorisation (tensorly), latent skills L, the contraction L x3 s, artifacts."""

import numpy as np
import pytest

from tbtl_learner.core.artifacts import load_latent_skills, load_policies, save_latent_skills, save_policies
from tbtl_learner.core.latent_skills import (
    contract,
    extract_latent_skills,
    factorise,
    stack_policies,
)


def policies(p: int = 6, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(p, 28, 2))


def test_shapes_and_full_rank_reconstruction():
    w = stack_policies(policies())
    assert w.shape == (28, 2, 6)
    f = factorise(w, (12, 2, 6))  # mode 1's unfolding (28 x 12) has rank 12
    assert f.core.shape == (12, 2, 6) and [u.shape for u in f.factors] == [(28, 12), (2, 2), (6, 6)]
    assert np.allclose(f.tensor(), w, atol=1e-10)
    for u in f.factors:  # orthonormal columns
        assert np.allclose(u.T @ u, np.eye(u.shape[1]), atol=1e-10)


def test_truncated_rank_is_the_best_fit_of_its_subspace():
    w = stack_policies(policies(10))
    f = factorise(w, (8, 2, 4))
    err = np.linalg.norm(f.tensor() - w) / np.linalg.norm(w)
    assert 0.0 < err < 1.0
    # Mode-3 truncation to rank 4 of a random tensor cannot beat the SVD bound of its mode-3 unfolding.
    sing = np.linalg.svd(w.reshape(-1, 10), compute_uv=False)
    assert err >= np.sqrt((sing[4:] ** 2).sum() / (sing**2).sum()) - 1e-9


def test_contraction_with_a_source_row_reproduces_that_source():
    src = policies(8)
    skills = extract_latent_skills(src, rank=8)  # full task rank: exact
    assert skills.latent.shape == (28, 2, 8)
    for p in range(8):
        assert np.allclose(contract(skills.latent, skills.source_task_weights[p]), src[p], atol=1e-9)
    # At a lower rank, L x3 U3[p] is the Tucker reconstruction of source p.
    low = extract_latent_skills(src, rank=3)
    f = factorise(stack_policies(src), (6, 2, 3))
    assert np.allclose(contract(low.latent, low.source_task_weights[2]), f.tensor()[:, :, 2], atol=1e-9)


def test_bad_shapes_are_named():
    with pytest.raises(ValueError, match="do not match latent skills"):
        contract(np.zeros((28, 2, 8)), np.zeros(7))
    with pytest.raises(ValueError, match="ranks"):
        factorise(np.zeros((28, 2, 4)), (28, 2, 5))
    with pytest.raises(ValueError, match="P policies"):
        stack_policies(np.zeros((28, 2)))


def test_artifacts_round_trip_and_bad_files(tmp_path):
    skills = extract_latent_skills(policies(), rank=4, metadata={"families": ["throw"]})
    path = save_latent_skills(skills, tmp_path / "skills.npz")
    loaded = load_latent_skills(path)
    assert np.array_equal(loaded.latent, skills.latent) and loaded.metadata["families"] == ["throw"]
    assert loaded.metadata["K"] == 4 and loaded.metadata["D"] == 28 and "code_version" in loaded.metadata
    assert "latent_shape: [28, 2, 4]" in loaded.describe()
    save_policies(tmp_path / "policies.npz", policies(3), {"families": ["bic"]})
    weights, meta = load_policies(tmp_path / "policies.npz")
    assert weights.shape == (3, 28, 2) and meta["kind"] == "policies"
    with pytest.raises(ValueError, match="expected 'latent_skills'"):
        load_latent_skills(tmp_path / "policies.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a readable"):
        load_latent_skills(tmp_path / "junk.npz")
    with pytest.raises(ValueError, match="no artifact"):
        load_latent_skills(tmp_path / "missing.npz")


def test_a_failed_write_leaves_the_previous_file(tmp_path, monkeypatch):
    import tbtl_learner.core.artifacts as module

    path = save_latent_skills(extract_latent_skills(policies(), rank=4), tmp_path / "s.npz")
    before = path.read_bytes()

    def crash(*_):
        raise OSError("disk full")

    monkeypatch.setattr(module.os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        save_latent_skills(extract_latent_skills(policies(seed=1), rank=4), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.npz"]  # no temp file left behind


def _span_angle_degrees(a: np.ndarray, b: np.ndarray) -> float:
    """Largest principal angle between the column spans of a and b (equal column counts), from its sine: the
    spectral norm of a's orthonormal basis less its projection on b's. (The arccos of the smallest cosine cannot
    resolve angles below about 1e-6 degrees in float64: a cosine one ulp under 1 is already 8.5e-7 degrees.)"""
    qa, qb = np.linalg.qr(a)[0], np.linalg.qr(b)[0]
    sine = np.linalg.norm(qa - qb @ (qb.T @ qa), 2)
    return float(np.degrees(np.arcsin(min(sine, 1.0))))


def test_full_rank_tensor_spans_the_matrix_basis_and_truncated_ranks_do_not():
    """At K1 = min(D, A K), K2 = A the latent skills span the top-K left singular vectors of the
    sources' DA x P matrix (Matrix's basis): Tensor is Matrix. Truncating mode 1 moves the span."""
    from tbtl_learner.core.methods import new_run
    from tbtl_learner.core.policy_classes import policy_class
    from tbtl_sim.core.tasks import target_variants

    scales = policy_class("rbf_pd").row_scales
    src = policies(12, seed=3) * scales  # rows in their own units, as real policies
    full = extract_latent_skills(src, rank=4, row_scales=scales)
    assert full.metadata["ranks"] == [8, 2, 4] and full.metadata["row_scaled"]  # K1 = min(D, A K)
    matrix = new_run("matrix", target_variants("reach", 1), full, rank=4).result().latent  # Matrix's basis, same sources
    in_units = lambda basis: (basis / scales[:, :, None]).reshape(-1, basis.shape[2])  # noqa: E731
    assert _span_angle_degrees(in_units(full.latent), in_units(matrix)) < 1e-6
    truncated = extract_latent_skills(src, rank=4, ranks=(3, 2), row_scales=scales)
    assert _span_angle_degrees(in_units(truncated.latent), in_units(matrix)) > 1.0


def test_the_rank_rule_finds_the_structure_the_sources_share():
    """Sources whose two actuator columns are (x, 2x) with x in a 4-dim subspace of R^28: K1 = 4 and K2 = 1
    hold every left-out source exactly (K = 4 skills), and they are the cheapest such ranks."""
    from tbtl_learner.core.latent_skills import choose_ranks, held_out_error

    rng = np.random.default_rng(0)
    basis = rng.normal(size=(28, 4))
    x = rng.normal(size=(10, 4)) @ basis.T  # P x D
    src = np.stack([x, 2 * x], axis=2)  # P x D x A
    assert held_out_error(src, (4, 1, 4)) < 1e-9
    assert held_out_error(src, (2, 2, 4)) > 0.1
    rule = choose_ranks(src, rank=4)
    assert rule["ranks"] == [4, 1, 4]
    assert rule["held_out_error"]["8,2"] < 1e-9 and rule["held_out_error"]["2,2"] > 0.1
    assert "2,1" not in rule["held_out_error"]  # 2 x 1 < K: fewer than 4 independent skills


def test_ella_lasso_with_an_orthonormal_basis_is_soft_thresholding():
    """Gamma = I, L^T L = I: s_j = sign(c_j) max(|c_j| - mu / 2, 0), c = L^T alpha (by hand)."""
    from tbtl_learner.core.ella import sparse_code

    basis = np.linalg.qr(np.random.default_rng(0).normal(size=(6, 3)))[0]
    alpha = basis @ np.array([1.0, -0.04, 0.3])
    s = sparse_code(alpha, basis, np.ones(6), mu=0.1)
    assert np.allclose(s, [0.95, 0.0, 0.25], atol=1e-9)


def test_ella_basis_update_is_the_minimiser_of_its_objective():
    """The gradient of lambda |L|^2 + (1/N) sum (alpha - L s)^T Gamma (alpha - L s) vanishes at the update."""
    from tbtl_learner.core.ella import update_basis

    rng = np.random.default_rng(1)
    alphas, gammas, codes = rng.normal(size=(5, 4)), rng.uniform(0.5, 2.0, (5, 4)), rng.normal(size=(5, 2))
    lam = 0.01
    basis = update_basis(alphas, gammas, codes, lam)
    gradient = 2 * lam * basis
    for alpha, gamma, s in zip(alphas, gammas, codes):
        gradient -= 2 / 5 * np.outer(gamma * (alpha - basis @ s), s)
    assert np.abs(gradient).max() < 1e-10
