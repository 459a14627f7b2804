"""PG-ELLA (Ammar et al. 2014) on CMA-ES: ELLA's shared basis for policy search (paper Sec. 4.3's ELLA competitors).

Rounds of per-task CMA-ES on W (``round_generations``) from ``L s_t``; after each round every target's solution
alpha_t (its ES mean) is sparse-coded in the shared basis L (L1 around the task's own solution, weighted by the ES's
curvature) and L is updated in closed form over the sources and the targets (:mod:`tbtl_learner.core.ella`);
L starts from the sources, each target's s from a random source's code (as Algorithm 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tbtl_learner.core.ella import initial_basis, sparse_code, update_basis
from tbtl_learner.core.methods.interface import (
    Candidate,
    Method,
    MethodConfig,
    Phase,
    Rollout,
    RunContext,
    RunState,
    require_sources,
)
from tbtl_learner.core.methods.search import Asked, WSearches, from_search, to_search


@dataclass(frozen=True)
class PgEllaConfig(MethodConfig):
    rank: int = 8  # k, ELLA's basis vectors
    sigma_w: float = 1.0  # sigma0 of each target's first round, in row-scale units
    round_generations: int = 6  # generations of per-task CMA-ES between two updates of L

    def validate(self) -> None:
        if self.rank < 1 or self.round_generations < 1 or not self.sigma_w > 0:
            raise ValueError(f"rank and round_generations must be >= 1 and sigma_w > 0, got {self.rank}, "
                             f"{self.round_generations}, {self.sigma_w}")


class PgElla(Method):
    Config = PgEllaConfig

    def __init__(self, config: PgEllaConfig, context: RunContext) -> None:
        self.config, self.policy, T = config, context.policy, context.task_count
        sources = require_sources(context, "pg_ella")
        alphas = np.array([to_search(self.policy, self.policy.repair(w)[0]) for w in sources.source_weights])
        self.basis, codes = initial_basis(alphas, config.rank)
        self.alphas, self.codes = list(alphas), list(codes)  # the sources', then the targets'
        self.gammas = [np.ones(alphas.shape[1]) for _ in alphas]
        self.task_codes = codes[context.rng.integers(len(alphas), size=T)].copy()
        self.sigma = [config.sigma_w] * T
        self.slot: list[int | None] = [None] * T  # each target's index in alphas once it has a solution
        self.searches = WSearches(context.searches, self.policy, self._references())
        self._start_round()

    def _references(self) -> list[np.ndarray]:
        return [from_search(self.policy, self.basis @ s) for s in self.task_codes]

    def _start_round(self) -> None:
        self.generations = 0
        for t, sigma in enumerate(self.sigma):
            self.searches.start(t, sigma)

    @property
    def phase(self) -> Phase:
        return Phase.W

    def ask(self, state: RunState) -> list[Candidate]:
        self._asked = Asked()
        return self.searches.ask(self._asked, range(len(self.sigma)))

    def tell(self, state: RunState, rollouts: list[Rollout], complete: bool) -> None:
        if complete:
            self._asked.tell(rollouts)
        self.generations += 1
        if self.generations >= self.config.round_generations:
            self._update_basis()

    def _update_basis(self) -> None:
        """alpha_t is target t's ES mean and Gamma_t the inverse of the ES's variances (normalised to mean 1: the
        directions the search narrowed are the steep ones); s_t is the lasso code of alpha_t in L, L ELLA's
        closed-form update over sources and targets; each target's next round starts from L s_t at the sigma its
        last one ended with."""
        for t, es in self.searches.es.items():
            alpha = to_search(self.policy, self.searches.reference[t]) + np.asarray(es.mean)
            gamma = 1.0 / np.maximum(es.sigma**2 * np.asarray(es.sm.variances), 1e-12)
            gamma /= gamma.mean()
            self.task_codes[t] = sparse_code(alpha, self.basis, gamma)
            if self.slot[t] is None:
                self.slot[t] = len(self.alphas)
                self.alphas.append(alpha)
                self.gammas.append(gamma)
                self.codes.append(self.task_codes[t])
            slot = self.slot[t]
            self.alphas[slot], self.gammas[slot], self.codes[slot] = alpha, gamma, self.task_codes[t]
            self.sigma[t] = float(es.sigma)
        self.basis = update_basis(self.alphas, self.gammas, self.codes)
        self.searches.reference = self._references()
        self._start_round()
