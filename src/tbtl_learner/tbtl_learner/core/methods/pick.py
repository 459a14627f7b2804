"""Choosing each target's start by rolling out candidates on it (charged to the budget like any rollout).

* :class:`SourcePick` (``s_init="best"``, ours; the paper starts from a random source): every source on every
  target, each target starting from the one with the lowest fitness there. With a race of k, two rounds: source c
  on target c mod T only, then the k best of that round on the other targets. With the guard, the default policy
  joins on every target, and a target it does better than every source is flagged ``from_default``.
* :class:`GivenRounds` (``s_init="given"``): the given starts of each target (e.g. contextual weights), the first
  of each rolled out first, then in rounds of one rollout the next start of each target that still fails.
"""

from __future__ import annotations

import numpy as np

from tbtl_learner.core.methods.interface import Candidate, Rollout, RunState


class SourcePick:
    """The pick over ``choices`` (one start policy or task-weight reconstruction per source)."""

    def __init__(self, choices: list[np.ndarray], task_count: int, budget: int, default: np.ndarray | None = None,
                 race: int = 0) -> None:
        self.sources, self.race = len(choices), race
        self.guard = default is not None
        self.choices = [list(choices) + ([default] if self.guard else []) for _ in range(task_count)]
        self.columns = [list(range(len(c))) for c in self.choices]
        if race:  # round 1: source c on target c mod T, the guard's default on every one
            self.columns = [[c for c in range(self.sources) if c % task_count == t] + ([self.sources] if self.guard
                                                                                      else []) for t in range(task_count)]
        self.fitness = np.full((task_count, len(self.choices[0])), np.inf)
        self.task_costs = np.full_like(self.fitness, np.inf)
        refuse_small_budget(self.size(), budget, "best", len(self.choices[0]), task_count)

    def size(self) -> int:
        return sum(len(columns) for columns in self.columns)

    def ask(self) -> list[Candidate]:
        return [Candidate(t, self.choices[t][c]) for t, columns in enumerate(self.columns) for c in columns]

    def tell(self, state: RunState, rollouts: list[Rollout]) -> bool:
        """Score a round; True while the pick goes on (a race's second round)."""
        for (t, c), r in zip([(t, c) for t, cols in enumerate(self.columns) for c in cols], rollouts):
            self.fitness[t, c] = r.fitness
            if r.cost is not None:
                self.task_costs[t, c] = r.task_cost
        return bool(self.race) and self._next_race_round(state)

    def _next_race_round(self, state: RunState) -> bool:
        """The race's sources with the lowest fitness in round 1 (each tried on one target) go on to the targets they
        were not tried on, cut to the budget left; False after round 2."""
        tried = np.isfinite(self.fitness[:, :self.sources])
        if tried.sum() > self.sources:
            return False
        best = np.argsort(np.where(tried, self.fitness[:, :self.sources], np.inf).min(axis=0), kind="stable")
        self.columns = [[int(c) for c in best[:self.race] if not tried[t, c]] for t in range(len(self.choices))]
        left = state.rollouts_left
        for columns in self.columns:
            del columns[max(left, 0):]
            left -= len(columns)
        return any(self.columns)

    def from_default(self) -> np.ndarray:
        """The targets on which the default policy did the task better than every source: a lower fitness and a lower
        task cost (where no source earns any catch reward, the default's lower action cost alone would win, and the
        sources' reconstructions are still the better start)."""
        if not self.guard:
            return np.zeros(len(self.choices), dtype=bool)
        f, costs = self.fitness, self.task_costs
        return (f[:, -1] < f[:, :-1].min(axis=1)) & (costs[:, -1] < costs[:, :-1].min(axis=1))

    def picks(self) -> np.ndarray:
        """Each target's source with the lowest fitness (the guard's default never counts)."""
        return self.fitness[:, :self.sources].argmin(axis=1)


class GivenRounds:
    """Rounds over ``starts`` (T lists of repaired policies); ``best`` is each target's best start tried so far."""

    def __init__(self, starts: list[list[np.ndarray]], budget: int) -> None:
        refuse_small_budget(len(starts), budget, "given", 1, len(starts))
        self.starts = starts
        self.round = 0
        self.tried: list[list[tuple[float, np.ndarray]]] = [[] for _ in starts]  # (fitness, start) rolled out
        self.tasks = list(range(len(starts)))  # the targets of this round

    def ask(self) -> list[Candidate]:
        return [Candidate(t, self.starts[t][self.round]) for t in self.tasks]

    def tell(self, state: RunState, rollouts: list[Rollout]) -> bool:
        """Score a round; True while a next round has a target that fails and has a start left."""
        for t, r in zip(self.tasks, rollouts):
            self.tried[t].append((r.fitness, r.weights))
        self.round += 1
        failing = [t for t, starts in enumerate(self.starts)
                   if not state.incumbent_success[t] and self.round < len(starts)]
        self.tasks = failing[:state.rollouts_left]
        return bool(self.tasks)

    def best(self) -> list[np.ndarray]:
        return [min(tried, key=lambda pair: pair[0])[1].copy() for tried in self.tried]


def given_starts(policy, start_weights, task_count: int) -> list[list[np.ndarray]]:
    """``start_weights`` (T x D x A, or T x n x D x A) as T lists of repaired starts; a bad shape is named."""
    shape = None if start_weights is None else np.shape(start_weights)
    T = task_count
    if shape not in ((T, *policy.shape),) and not (shape and len(shape) == 4 and shape[0] == T and shape[1] >= 1
                                                   and shape[2:] == policy.shape):
        raise ValueError(f"s_init=given needs start_weights of shape {(T, *policy.shape)} or (T, n, "
                         f"{', '.join(map(str, policy.shape))}) with T = {T}, got {shape}")
    given = np.asarray(start_weights, dtype=float).reshape(T, -1, *policy.shape)
    return [[policy.repair(w)[0] for w in task] for task in given]


def refuse_small_budget(size: int, budget: int, s_init: str, starts: int, task_count: int) -> None:
    if size > budget:
        raise ValueError(f"a budget of {budget} rollouts is less than the {size} rollouts of s_init={s_init}'s first "
                         f"generation ({starts} start(s) x {task_count} target(s)); give at least that many")
