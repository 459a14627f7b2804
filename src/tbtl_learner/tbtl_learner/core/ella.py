"""ELLA's shared basis, as PG-ELLA (Ammar et al. 2014) uses it for policy search. Pure numpy.

Every task t has its own solution alpha_t (a d-vector of policy parameters, here in search units)
and a curvature Gamma_t (d, the diagonal of a Hessian estimate). ELLA models alpha_t ~ L s_t with a
shared basis L (d x k) and sparse task weights s_t:

* ``sparse_code``: s_t = argmin_s (alpha_t - L s)^T Gamma_t (alpha_t - L s) + mu |s|_1 (coordinate
  descent on the lasso);
* ``update_basis``: L = argmin_L lambda |L|_F^2 + (1/N) sum_t (alpha_t - L s_t)^T Gamma_t (alpha_t - L s_t),
  in closed form: vec(L) = (lambda I + (1/N) sum_t (s_t s_t^T) kron Gamma_t)^-1 (1/N) sum_t vec(Gamma_t alpha_t s_t^T).

How a run gets alpha_t and Gamma_t from CMA-ES is in :mod:`tbtl_learner.core.methods.pg_ella`.
"""

from __future__ import annotations

import numpy as np

ELLA_MU = 0.1  # L1 weight on s (search units)
ELLA_LAMBDA = 1e-3  # ridge on L
LASSO_SWEEPS = 200


def sparse_code(alpha: np.ndarray, basis: np.ndarray, gamma: np.ndarray, mu: float = ELLA_MU,
                sweeps: int = LASSO_SWEEPS) -> np.ndarray:
    """The lasso s = argmin (alpha - L s)^T diag(gamma) (alpha - L s) + mu |s|_1, by coordinate descent."""
    basis = np.asarray(basis, dtype=float)
    weighted = basis * np.asarray(gamma, dtype=float)[:, None]
    gram = basis.T @ weighted  # L^T Gamma L
    corr = weighted.T @ np.asarray(alpha, dtype=float)  # L^T Gamma alpha
    s = np.zeros(basis.shape[1])
    for _ in range(sweeps):
        previous = s.copy()
        for j in range(len(s)):
            if gram[j, j] <= 0.0:
                s[j] = 0.0
                continue
            rho = corr[j] - gram[j] @ s + gram[j, j] * s[j]
            s[j] = np.sign(rho) * max(abs(rho) - mu / 2.0, 0.0) / gram[j, j]
        if np.max(np.abs(s - previous)) < 1e-10:
            break
    return s


def update_basis(alphas, gammas, codes, lam: float = ELLA_LAMBDA) -> np.ndarray:
    """ELLA's closed-form basis for the tasks' (alpha_t, Gamma_t, s_t)."""
    alphas, gammas, codes = (np.asarray(a, dtype=float) for a in (alphas, gammas, codes))
    n, d = alphas.shape
    k = codes.shape[1]
    a = lam * np.eye(d * k)
    b = np.zeros(d * k)
    for alpha, gamma, s in zip(alphas, gammas, codes):
        a += np.kron(np.outer(s, s), np.diag(gamma)) / n
        b += np.outer(gamma * alpha, s).ravel(order="F") / n
    return np.linalg.solve(a, b).reshape((d, k), order="F")


def initial_basis(alphas: np.ndarray, rank: int, lam: float = ELLA_LAMBDA, mu: float = ELLA_MU) -> tuple[np.ndarray, np.ndarray]:
    """L from the sources' solutions (Gamma = I): the top-k principal directions scaled by their singular
    values (over sqrt N), then one ELLA pass (code every source, update L). Returns L and the codes."""
    alphas = np.asarray(alphas, dtype=float)
    n, d = alphas.shape
    k = min(rank, n, d)
    u, sing, _ = np.linalg.svd(alphas.T, full_matrices=False)
    basis = u[:, :k] * sing[:k] / np.sqrt(n)
    ones = np.ones((n, d))
    codes = np.array([sparse_code(a, basis, g, mu) for a, g in zip(alphas, ones)])
    basis = update_basis(alphas, ones, codes, lam)
    codes = np.array([sparse_code(a, basis, g, mu) for a, g in zip(alphas, ones)])
    return basis, codes
