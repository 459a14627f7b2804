"""The contract between a learning method and the run loop (as pycma's ask/tell: no implementation here).

A method proposes a generation's policies (:meth:`Method.ask`), is told how they did
(:meth:`Method.tell`) and says when it is done; the run loop (:mod:`.loop`) performs the rollouts,
charges the budget, keeps each task's incumbent and checkpoints. A method never runs a rollout.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

import numpy as np

from tbtl_learner.core.latent_skills import LatentSkills
from tbtl_learner.core.policy_classes import PolicyClass
from tbtl_sim.core.tasks import TaskVariant


class Phase(StrEnum):
    """What a generation searches (the value is what progress reports and files carry)."""

    PICK = "pick"  # start policies tried on the targets, each target's start chosen from them
    W = "w"  # per-task CMA-ES on the full W
    S = "s"  # Algorithm 1: the task weights s_t, the latent skills L fixed
    L = "l"  # Algorithm 1: L, every s_t fixed
    F = "f"  # constructive MTL: the Tucker factors G, U1, U2, U3 (Eq. 5)


@dataclass(frozen=True)
class MethodConfig:
    """A method's options; a subclass's defaults are the method as the report names it. ``RETIRED``: options the
    code no longer has, each with the value the code now always runs as and the commit that removed it (a frozen
    protocol or a tuning record that names one at that value still runs: :func:`tbtl_learner.core.methods.method_config`)."""

    RETIRED: ClassVar[dict[str, tuple[object, str]]] = {}

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming a bad option."""


@dataclass(frozen=True)
class Candidate:
    """One rollout a method asks for: policy ``weights`` (D x A) on task ``task``."""

    task: int
    weights: np.ndarray
    point: tuple[int, int] | None = None  # (search, sample) whose fitness this rollout adds to; None: scored alone
    repair: bool = True  # False: an incumbent tried as it is (already repaired)

    @property
    def cut_rank(self) -> tuple[int, int]:
        """The order in which a generation cut to the budget keeps rollouts: sample by sample across the searches
        (so every search keeps some), rollouts scored alone first."""
        return (-1, 0) if self.point is None else (self.point[1], self.point[0])


@dataclass(frozen=True)
class Rollout:
    """A candidate's outcome as the loop scored it."""

    candidate: Candidate
    weights: np.ndarray  # the policy rolled out (repaired)
    fitness: float  # what a search ranks it by: J (+ keep-in term) + gain-repair excess + L2 on the weights
    cost: float | None  # the paper's J; None if the rollout failed (a fault, a NaN cost)
    task_cost: float  # the catch term of J
    is_incumbent: bool = False  # right after it was scored, this policy was its task's incumbent


@dataclass(frozen=True)
class RunContext:
    """What a method is built from; ``rng`` and ``searches`` are the run's, shared by all its parts."""

    targets: list[TaskVariant]
    policy: PolicyClass
    budget: int
    rng: np.random.Generator
    searches: object  # tbtl_learner.core.methods.search.SearchFactory
    sources: LatentSkills | None = None
    start_weights: np.ndarray | None = None
    seed: int = 0  # the run's

    @property
    def task_count(self) -> int:
        return len(self.targets)


@dataclass(frozen=True)
class RunState:
    """The run as a method sees it between rollouts: each task's incumbent and the budget used."""

    incumbent_weights: list[np.ndarray]
    incumbent_success: np.ndarray  # (T,) bool
    incumbent_task_cost: np.ndarray  # (T,) the catch term of each incumbent
    rollouts_used: int
    budget: int

    @property
    def rollouts_left(self) -> int:
        return self.budget - self.rollouts_used


class Method(ABC):
    """A learning method: a state machine of generations, pickled with the run for checkpoints."""

    Config: ClassVar[type[MethodConfig]]
    needs_sources: ClassVar[bool] = True

    @property
    @abstractmethod
    def phase(self) -> Phase:
        """What the next generation searches."""

    @abstractmethod
    def ask(self, state: RunState) -> list[Candidate]:
        """The next generation's rollouts."""

    @abstractmethod
    def tell(self, state: RunState, rollouts: list[Rollout], complete: bool) -> None:
        """Their outcomes, in the order asked (``complete`` False: the generation was cut to the budget)."""

    def done(self, state: RunState) -> bool:
        """True when the method has nothing more to try (the loop also stops at the budget)."""
        return False

    def latent_skills(self) -> np.ndarray | None:
        """The final basis L (D x A x K), for methods with one."""
        return None

    def from_default(self) -> np.ndarray | None:
        """(T,) bool: the targets searched from the default policy (a guard), for methods with one."""
        return None


def require_sources(context: RunContext, name: str) -> LatentSkills:
    if context.sources is None:
        raise ValueError(f"method {name} needs source policies / latent skills")
    return context.sources
