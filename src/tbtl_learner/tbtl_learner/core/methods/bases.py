"""Matrix and Latent: Algorithm 1 (:mod:`.algorithm1`) from another initial basis than the sources' Tucker factors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tbtl_learner.core.methods.algorithm1 import Algorithm1Config, Tensor
from tbtl_learner.core.methods.interface import RunContext, require_sources


@dataclass(frozen=True)
class MatrixConfig(Algorithm1Config):
    """Matrix (paper Sec. 4.2): transfers across tasks only."""


@dataclass(frozen=True)
class LatentConfig(Algorithm1Config):
    """Latent: multi-task RL from a random basis (a curriculum's first stage)."""

    latent_init_scale: float = 0.3  # std of the random L, in row-scale units

    def validate(self) -> None:
        super().validate()
        if self.s_init != "random":
            raise ValueError("latent starts from a random basis: it has no sources to pick from (s_init=random)")


def matrix_basis(context: RunContext, config: Algorithm1Config):
    """The sources as a DA x P matrix (search units): its top-K left singular vectors scaled by their singular values,
    and each source's coefficients in them (W_p ~ basis x3 v_p)."""
    scales = context.policy.row_scales
    w = np.asarray(require_sources(context, "matrix").source_weights) / scales
    p, d, a = w.shape
    u, sing, vt = np.linalg.svd(w.reshape(p, d * a).T, full_matrices=False)
    k = min(config.rank, p)
    return (u[:, :k] * sing[:k]).reshape(d, a, k) * scales[:, :, None], vt[:k].T.copy()



class Matrix(Tensor):
    Config = MatrixConfig
    initial_basis = staticmethod(matrix_basis)


class Latent(Tensor):
    """Random slices around ones that sum to the default policy (s starts around 1)."""

    Config = LatentConfig
    needs_sources = False

    @staticmethod
    def initial_basis(context: RunContext, config: LatentConfig):
        pc, k = context.policy, config.rank
        basis = context.rng.normal(0.0, config.latent_init_scale, (*pc.shape, k)) * pc.row_scales[:, :, None]
        return basis + pc.default[:, :, None] / k, None

    @staticmethod
    def initial_s(context: RunContext, latent: np.ndarray, coefficients: None):
        k = latent.shape[2]
        return np.full(k, 0.3), context.rng.normal(1.0, 0.3, (context.task_count, k))
