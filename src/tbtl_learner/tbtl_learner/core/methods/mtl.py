"""Constructive multi-task learning of the *source* tasks (paper Sec. 3.3, Algorithm 1's "Multi-task learn source
tasks"): the factors G, U1, U2, U3 of their Tucker factorisation (initialised by HOSVD) are searched together by one
CMA-ES, every candidate multiplied out (Eq. 5) and rolled out on every task, with L1 on U3 and L2 on the others.
The targets are the sources' own tasks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tbtl_learner.core.latent_skills import TuckerFactors, factorise, stack_policies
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
from tbtl_learner.core.methods.search import Asked


@dataclass(frozen=True)
class MtlConfig(MethodConfig):
    rank: int = 8  # K, the task mode's rank when the sources carry no ranks
    sigma_f: float = 0.1  # sigma0 on the factors, in units of each factor's initial spread
    l1: float = 1e-2  # weight of |U3|_1
    l2: float = 1e-3  # weight of |G|^2 + |U1|^2 + |U2|^2

    def validate(self) -> None:
        if self.rank < 1 or not self.sigma_f > 0 or self.l1 < 0 or self.l2 < 0:
            raise ValueError(f"mtl needs rank >= 1, sigma_f > 0, l1, l2 >= 0; got {self.rank}, {self.sigma_f}, "
                             f"{self.l1}, {self.l2}")


class ConstructiveMtl(Method):
    Config = MtlConfig

    def __init__(self, config: MtlConfig, context: RunContext) -> None:
        self.config, self.policy, T = config, context.policy, context.task_count
        sources = require_sources(context, "mtl")
        if len(sources.source_weights) != T:
            raise ValueError(f"mtl learns the sources' own {len(sources.source_weights)} tasks; got {T} targets")
        ranks = sources.metadata.get("ranks", (min(self.policy.rows, 2 * min(config.rank, T)), 2, min(config.rank, T)))
        factors = factorise(stack_policies(np.asarray(sources.source_weights) / self.policy.row_scales), tuple(ranks),
                            context.seed)  # in search units, as the sources' latent skills
        blocks = [factors.core, *factors.factors]
        self.shapes = [block.shape for block in blocks]
        self.reference = np.concatenate([block.ravel() for block in blocks])
        self.scale = np.concatenate([np.full(block.size, max(float(block.std()), 1e-3)) for block in blocks])
        self.es = context.searches.new(np.zeros(self.reference.size), config.sigma_f, diagonal=True)
        self.task_count = T

    @property
    def phase(self) -> Phase:
        return Phase.F

    def factors_of(self, x: np.ndarray) -> TuckerFactors:
        """The factors G, U1, U2, U3 of a search point."""
        flat, blocks, start = self.reference + self.scale * x, [], 0
        for shape in self.shapes:
            size = int(np.prod(shape))
            blocks.append(flat[start:start + size].reshape(shape))
            start += size
        return TuckerFactors(blocks[0], blocks[1:])

    def penalty(self, x: np.ndarray) -> float:
        f = self.factors_of(x)
        return self.config.l1 * float(np.abs(f.factors[2]).sum()) + self.config.l2 * float(
            (f.core**2).sum() + (f.factors[0] ** 2).sum() + (f.factors[1] ** 2).sum())

    def ask(self, state: RunState) -> list[Candidate]:
        self._asked = Asked()
        e = self._asked.add(self.es, self.es.ask())
        candidates = []
        for c, x in enumerate(self._asked.points[e]):
            self._asked.offsets[(e, c)] = self.penalty(x)
            tensor = self.factors_of(x).tensor() * self.policy.row_scales[:, :, None]  # Eq. (5), a slice per task
            candidates += [Candidate(t, tensor[:, :, t], (e, c)) for t in range(self.task_count)]
        return candidates

    def tell(self, state: RunState, rollouts: list[Rollout], complete: bool) -> None:
        if complete:
            self._asked.tell(rollouts)
