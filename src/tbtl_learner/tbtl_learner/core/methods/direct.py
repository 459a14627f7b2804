"""Scratch and Direct (paper Sec. 4.2): per task, CMA-ES on the full W.

* Scratch: from the default policy (Theta = 0, default PD gains);
* Direct: from a learned source policy, chosen at random per target (the paper's warm start), or
  ``s_init="best"``: each target's best source (ours: every source rolled out on every target first),
  ``"own"``: source t for target t (refining sources on their own tasks), ``"given"``: from the start policies
  handed to the run (several per target are tried in rounds while the target fails).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
from tbtl_learner.core.methods.pick import GivenRounds, SourcePick, given_starts
from tbtl_learner.core.methods.search import Asked, WSearches


@dataclass(frozen=True)
class ScratchConfig(MethodConfig):
    """Scratch: CMA-ES on W from the default policy."""

    sigma_w: float = 1.0  # CMA-ES sigma0 on W, in row-scale units

    def validate(self) -> None:
        if not self.sigma_w > 0:
            raise ValueError(f"sigma_w must be > 0, got {self.sigma_w}")


@dataclass(frozen=True)
class DirectConfig(ScratchConfig):
    """Direct: CMA-ES on W from a source policy."""

    s_init: str = "random"  # random (the paper) | best | own | given

    def validate(self) -> None:
        super().validate()
        if self.s_init not in ("random", "best", "own", "given"):
            raise ValueError(f"s_init must be random, best, own or given, got {self.s_init!r}")


class Scratch(Method):
    """Per-task W searches from fixed starts, all at sigma_w, every generation every task."""

    Config = ScratchConfig
    needs_sources = False

    def __init__(self, config: ScratchConfig, context: RunContext) -> None:
        self.config, self.context = config, context
        self.pick: SourcePick | GivenRounds | None = None  # a start pick first (Direct's best and given starts)
        self.searches = WSearches(context.searches, context.policy, self._starts())
        self._start_searches()

    def _starts(self) -> list[np.ndarray]:
        return [self.context.policy.default.copy() for _ in range(self.context.task_count)]

    def _start_searches(self) -> None:
        for t in range(self.context.task_count):
            self.searches.start(t, self.config.sigma_w)

    @property
    def phase(self) -> Phase:
        return Phase.W if self.pick is None else Phase.PICK

    def ask(self, state: RunState) -> list[Candidate]:
        if self.pick is not None:
            return self.pick.ask()
        self._asked = Asked()
        return self.searches.ask(self._asked, range(self.context.task_count))

    def tell(self, state: RunState, rollouts: list[Rollout], complete: bool) -> None:
        if self.pick is None:
            if complete:
                self._asked.tell(rollouts)
        elif not self.pick.tell(state, rollouts):
            self._end_pick(state)

    def _end_pick(self, state: RunState) -> None:
        pass


class Direct(Scratch):
    """Scratch's search from a source policy per target (or the best of those tried on it)."""

    Config = DirectConfig
    needs_sources = True

    def _starts(self) -> list[np.ndarray]:
        cfg, pc, T = self.config, self.context.policy, self.context.task_count
        sources = np.asarray(require_sources(self.context, "direct").source_weights)
        if cfg.s_init == "given":
            self.pick = GivenRounds(given_starts(pc, self.context.start_weights, T), self.context.budget)
            return [starts[0] for starts in self.pick.starts]
        if cfg.s_init == "own" and len(sources) != T:
            raise ValueError(f"s_init=own needs one source per target; got {len(sources)} sources for {T} targets")
        picks = np.arange(T) if cfg.s_init == "own" else self.context.rng.integers(len(sources), size=T)
        if cfg.s_init == "best":
            self.pick = SourcePick([pc.repair(w)[0] for w in sources], T, self.context.budget)
        return [pc.repair(w)[0] for w in sources[picks]]

    def _start_searches(self) -> None:
        if self.pick is None:
            super()._start_searches()

    def _end_pick(self, state: RunState) -> None:
        if isinstance(self.pick, GivenRounds):
            self.searches.reference = self.pick.best()
        else:
            self.searches.reference = [self.pick.choices[t][j].copy() for t, j in enumerate(self.pick.picks())]
        self.pick = None
        super()._start_searches()
