"""Algorithm 1 (paper Sec. 3.3): each target's policy is ``W_t = L x3 s_t``; CMA-ES alternates on s (L fixed) and on L.

    Initialise L with the task-agnostic tensor W' = G x1 U1 x2 U2       (tensor_basis; Eqs. 5-6)
    Initialise s as one random source task                               (s_t: a random source's row of U3)
    while not converged:
        Fix L and update s with CMA-ES                                   (Phase.S: one ES per target)
        Fix s and update L with CMA-ES                                   (Phase.L: one ES, scored on all targets)

Matrix and Latent are this method with another initial basis: Matrix the top-K left singular vectors of the
sources' DA x P matrix (sharing across tasks only), Latent a random L with s around 1 (multi-task RL from scratch,
a curriculum's first stage). s is searched in units of the spread of the sources' task weights, L in units of
``row_scales / rms(s)``; a phase's block is handed over at its ES mean, and each ES resumes where it stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tbtl_learner.core.latent_skills import contract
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
from tbtl_learner.core.methods.pick import SourcePick
from tbtl_learner.core.methods.search import Asked


@dataclass(frozen=True)
class Algorithm1Config(MethodConfig):
    """Tensor as the paper runs it; Matrix and Latent take the same options."""

    rank: int = 8  # K, latent skills (Matrix: singular vectors; Latent: random slices)
    sigma_s: float = 0.5  # CMA-ES sigma0 on s, in units of the sources' spread of task weights
    sigma_l: float = 0.2  # sigma0 on L, in units of row_scales / rms(s)
    s_generations: int = 6  # generations of a phase on s
    l_generations: int = 3  # generations of a phase on L
    s_init: str = "random"  # random: one random source (Algorithm 1); best: each target's best source (ours)

    def validate(self) -> None:
        if self.rank < 1 or self.s_generations < 1 or self.l_generations < 1:
            raise ValueError(f"rank and phase lengths must be >= 1, got {self.rank}, {self.s_generations}, "
                             f"{self.l_generations}")
        if self.s_init not in ("random", "best"):
            raise ValueError(f"s_init must be random or best for Algorithm 1, got {self.s_init!r}")
        if not (self.sigma_s > 0 and self.sigma_l > 0):
            raise ValueError(f"sigma_s and sigma_l must be > 0, got {self.sigma_s}, {self.sigma_l}")


class Alternation:
    """``while not converged: fix L, update s; fix s, update L`` over ``tasks`` (Phase.S first)."""

    def __init__(self, context: RunContext, config: Algorithm1Config, latent, task_weights, s_scale) -> None:
        self.context, self.config = context, config
        self.latent, self.task_weights, self.s_scale = latent, task_weights, s_scale
        self.tasks = list(range(context.task_count))
        self.phase, self.generations, self.es_s, self.es_l = Phase.S, 0, None, None

    def start(self, phase: Phase) -> None:
        """Phase S or L begins; its ES (made at its first start, in coordinates fixed then) resumes."""
        self.phase, self.generations = phase, 0
        if phase == Phase.S and self.es_s is None:
            self.s_reference = self.task_weights.copy()
            self.es_s = [self.context.searches.new(np.zeros(len(self.s_scale)), self.config.sigma_s) for _ in self.tasks]
        elif phase == Phase.L and self.es_l is None:
            self.l_reference = self.latent.copy()
            rms = math.sqrt(float(np.mean(self.task_weights**2))) or 1.0
            self.l_scale = np.broadcast_to(self.context.policy.row_scales[:, :, None] / rms, self.latent.shape).copy()
            self.es_l = self.context.searches.new(np.zeros(self.latent.size), self.config.sigma_l, diagonal=True)

    def ask(self, asked: Asked) -> list[Candidate]:
        if self.phase == Phase.S:  # Fix L and update s: target t's point x is s_t = s_ref + s_scale * x
            candidates = []
            for i, t in enumerate(self.tasks):
                e = asked.add(self.es_s[i], self.es_s[i].ask())
                candidates += [Candidate(t, contract(self.latent, self.s_reference[t] + self.s_scale * x), (e, c))
                               for c, x in enumerate(asked.points[e])]
            return candidates
        e = asked.add(self.es_l, self.es_l.ask())  # Fix s and update L: one point, rolled out on every target
        latents = [self.l_reference + self.l_scale * x.reshape(self.latent.shape) for x in asked.points[e]]
        return [Candidate(t, contract(latent, self.task_weights[t]), (e, c)) for c, latent in enumerate(latents)
                for t in self.tasks]

    def advance(self) -> None:
        """A generation ended: after a phase's generations, its block takes its ES mean and the other phase starts."""
        self.generations += 1
        if self.phase == Phase.S and self.generations >= self.config.s_generations:
            for t, es in zip(self.tasks, self.es_s):
                self.task_weights[t] = self.s_reference[t] + self.s_scale * np.asarray(es.mean)
            self.start(Phase.L)
        elif self.phase == Phase.L and self.generations >= self.config.l_generations:
            self.latent = self.l_reference + self.l_scale * np.asarray(self.es_l.mean).reshape(self.latent.shape)
            self.start(Phase.S)

    def remove(self, t: int) -> None:
        """Task t leaves the alternation (ours: it is searched on its own)."""
        if self.es_s is not None:
            del self.es_s[self.tasks.index(t)]
        self.tasks.remove(t)


def tensor_basis(context: RunContext, config: Algorithm1Config):
    """L = G x1 U1 x2 U2 of the sources' Tucker factors and each source's task weights (its row of U3)."""
    sources = require_sources(context, "tensor")
    return np.array(sources.latent), np.array(sources.source_task_weights)


def initial_weights(context: RunContext, latent: np.ndarray, coefficients: np.ndarray):
    """(s_scale, s_t from one random source's coefficients)."""
    picks = context.rng.integers(len(coefficients), size=context.task_count)
    return np.maximum(coefficients.std(axis=0), 1e-6), coefficients[picks].copy()


class Tensor(Method):
    """Algorithm 1 from the basis ``initial_basis`` gives."""

    Config = Algorithm1Config
    initial_basis = staticmethod(tensor_basis)

    def __init__(self, config: Algorithm1Config, context: RunContext) -> None:
        self.config = config
        latent, coefficients = self.initial_basis(context, config)
        s_scale, task_weights = self.initial_s(context, latent, coefficients)
        self.alternation = Alternation(context, config, latent, task_weights, s_scale)
        self.pick = None
        if config.s_init == "best":  # ours: each target's s from the source that does best on it
            self.pick = SourcePick([contract(latent, s) for s in coefficients], context.task_count, context.budget)
            self.coefficients = coefficients
        else:
            self.alternation.start(Phase.S)

    initial_s = staticmethod(initial_weights)

    @property
    def phase(self) -> Phase:
        return Phase.PICK if self.pick is not None else self.alternation.phase

    def ask(self, state: RunState) -> list[Candidate]:
        if self.pick is not None:
            return self.pick.ask()
        self._asked = Asked()
        return self.alternation.ask(self._asked)

    def tell(self, state: RunState, rollouts: list[Rollout], complete: bool) -> None:
        if self.pick is not None:
            if not self.pick.tell(state, rollouts):
                self.alternation.task_weights = self.coefficients[self.pick.picks()].copy()
                self.pick = None
                self.alternation.start(Phase.S)
            return
        if complete:
            self._asked.tell(rollouts)
        self.alternation.advance()

    def latent_skills(self) -> np.ndarray:
        return self.alternation.latent
