"""The run loop, apart from the methods: rollouts, exact budget charging, incumbents, progress, checkpoints.

Every method is charged the same way: one rollout of one task is one unit of budget, and every run spends its
budget exactly: the last generation is cut to the rollouts that are left (taken sample by sample from every
search, so every task keeps some) and only updates the incumbents. A search's fitness adds to the paper's J the
keep-in term (``keep_in``, ours), the squared excess of the gains the policy class repaired (in scale units) and
``weight_decay * |(W - W_default) / row_scales|^2`` (the paper's L2 on the output weights), the same for every
method; reported costs are J alone. A rollout that fails (a fault, a NaN cost) scores ``FAILED_COST`` and is
counted in ``failed_rollouts``, not in ``total_cost``. The run pickles (its method and pycma's ES included) into a
versioned checkpoint after every generation, so a resumed run ends with the same result as an uninterrupted one.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tbtl_learner.core.artifacts import atomic_write_bytes
from tbtl_learner.core.evaluation import Evaluator, RolloutJob
from tbtl_learner.core.methods.interface import Candidate, Method, MethodConfig, Phase, Rollout, RunContext, RunState
from tbtl_learner.core.methods.search import SearchFactory
from tbtl_learner.core.policy_classes import PolicyClass, policy_class
from tbtl_sim.core.tasks import TaskVariant

FAILED_COST = 1e6  # the fitness of a rollout that could not be run or scored: counted, never silently scored
CHECKPOINT_FORMAT = "tbtl-learning-run"
CHECKPOINT_VERSION = 2  # 1: the single-class learner's pickles, which cannot resume here


@dataclass(frozen=True)
class RunConfig:
    """What every method's run shares (cleanrl style: one docstring per field)."""

    budget: int = 2000  # rollouts, all tasks together
    seed: int = 0
    policy: str = "rbf_pd"  # the policy class searched (tbtl_learner.core.policy_classes)
    weight_decay: float = 1e-3  # L2 on (W - W_default) / row_scales in the fitness
    keep_in: float = 0.0  # ours: weight of the catch term once more at the episode's end, in the fitness only

    def __post_init__(self) -> None:
        if self.budget < 1:
            raise ValueError(f"budget must be >= 1 rollout, got {self.budget}")
        policy_class(self.policy)  # raises on an unknown class
        if self.weight_decay < 0 or self.keep_in < 0:
            raise ValueError(f"weight_decay and keep_in must be >= 0, got {self.weight_decay}, {self.keep_in}")


@dataclass
class Progress:
    """One generation's numbers."""

    generation: int
    phase: str
    rollouts_used: int
    mean_cost: float  # J, mean over this generation's rollouts that ran (NaN if none did)
    best_cost: float  # best J seen so far over all tasks
    success_rate: float  # of the tasks' incumbents
    task_costs: list[float] = field(default_factory=list)
    task_success: list[bool] = field(default_factory=list)


@dataclass
class LearnResult:
    weights: np.ndarray  # T x D x A, each task's best policy (repaired)
    costs: np.ndarray  # (T,) J of those policies
    success: np.ndarray  # (T,) bool
    total_cost: float  # sum of J over every rollout of the run that ran (failed ones are counted apart)
    rollouts_used: int  # every rollout charged to the budget, failed ones included
    history: list[Progress]
    latent: np.ndarray | None  # the final basis (D x A x K), methods with one
    failed_rollouts: int = 0  # rollouts that could not be run or scored: FAILED_COST in the fitness
    in_cup_at_end: np.ndarray | None = None  # (T,) bool: the catch families' ball in the cup when each best episode ended
    task_total_cost: np.ndarray | None = None  # (T,) the part of total_cost spent on each task's rollouts
    task_rollouts: np.ndarray | None = None  # (T,) the rollouts of each task (they sum to rollouts_used)
    from_default: np.ndarray | None = None  # (T,) bool: the targets searched from the default policy (a guard)

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success))


def keep_in_term(spec, keep_in: float, result) -> float:
    """Ours (``keep_in`` > 0): ``keep_in * min(b1 d_end^2 - b, 0)`` with d_end the ball's distance from the cup's inner
    centre when the episode ends: the catch term once more at the end, so a ball that is caught and stays in earns
    it twice. In the fitness only; reported costs stay the paper's J."""
    d = float(getattr(result, "end_distance", float("nan")))
    if not keep_in or not math.isfinite(d) or not spec.b1:
        return 0.0
    return keep_in * min(spec.b1 * d * d - spec.b, 0.0)


class Incumbents:
    """Each task's best rollout so far, by its objective (J plus the keep-in term), and what each task spent."""

    def __init__(self, policy: PolicyClass, task_count: int) -> None:
        T = task_count
        self.cost, self.objective = np.full(T, np.inf), np.full(T, np.inf)
        self.weights = [policy.default.copy() for _ in range(T)]
        self.success, self.in_cup = np.zeros(T, dtype=bool), np.zeros(T, dtype=bool)
        self.in_cup_known = np.ones(T, dtype=bool)  # the incumbent's ball was simulated to the episode's end
        self.task_cost = np.full(T, np.nan)  # the catch term of each incumbent
        self.task_total_cost, self.task_rollouts = np.zeros(T), np.zeros(T, dtype=int)

    def record(self, t: int, w: np.ndarray, result, objective_extra: float) -> tuple[float | None, float]:
        """(J, objective) of a rollout of task t, its incumbent updated; (None, FAILED_COST) if it failed."""
        j = float(result.cost)
        self.task_rollouts[t] += 1
        if not math.isfinite(j) or result.fault:
            return None, FAILED_COST
        self.task_total_cost[t] += j
        objective = j + objective_extra
        if objective < self.objective[t]:
            self.objective[t], self.cost[t] = objective, j
            self.weights[t], self.success[t] = w, bool(result.success)
            self.note_in_cup(t, result)
            self.task_cost[t] = float(result.task_cost)
        return j, objective

    def note_in_cup(self, t: int, result) -> None:
        self.in_cup[t] = bool(getattr(result, "in_cup_at_end", False))
        self.in_cup_known[t] = bool(getattr(result, "ball_to_end", True))


class LearningRun:
    """One learning run of ``method`` (a :class:`Method` class) with its ``config`` on ``targets`` within
    ``run.budget`` (the registry's ``new_run`` makes one by the method's name)."""

    def __init__(self, targets: list[TaskVariant], method: type[Method], config: MethodConfig,
                 run: RunConfig = RunConfig(), sources=None, start_weights: np.ndarray | None = None) -> None:
        if not isinstance(config, method.Config):
            raise ValueError(f"{type(config).__name__} is not the config of {method.__name__}")
        if not targets:
            raise ValueError("at least one target task is needed")
        self.targets, self.method_config, self.config = list(targets), config, run
        pc = self.policy_class
        if sources is not None and np.asarray(sources.source_weights).shape[1:] != pc.shape:
            raise ValueError(f"source policies of shape {np.asarray(sources.source_weights).shape[1:]} are not "
                             f"{run.policy} policies ({pc.shape})")
        context = RunContext(self.targets, pc, run.budget, np.random.default_rng(run.seed), SearchFactory(run.seed),
                             sources, start_weights, run.seed)
        self.incumbents = Incumbents(pc, len(self.targets))
        self.total_cost, self.failed_rollouts, self.rollouts_used, self.generation = 0.0, 0, 0, 0
        self.history: list[Progress] = []
        self.method: Method = method(config, context)

    @property
    def policy_class(self) -> PolicyClass:
        return policy_class(self.config.policy)

    @property
    def finished(self) -> bool:
        return self.rollouts_used >= self.config.budget or self.method.done(self.state())

    def state(self) -> RunState:
        i = self.incumbents
        return RunState(i.weights, i.success, i.task_cost, self.rollouts_used, self.config.budget)

    def step(self, evaluator: Evaluator) -> Progress | None:
        """One generation: the method asks, every rollout in one batch (cut to the budget), the method is told."""
        if self.finished:
            return None
        phase = self.method.phase
        candidates = self.method.ask(self.state())
        left = self.config.budget - self.rollouts_used
        complete = len(candidates) <= left
        if not complete:
            keep = sorted(sorted(range(len(candidates)), key=lambda i: candidates[i].cut_rank)[:left])
            candidates = [candidates[i] for i in keep]
        rollouts = self._roll_out(candidates, evaluator)
        mean_cost = self._account([r.cost for r in rollouts])
        self.method.tell(self.state(), rollouts, complete)
        i = self.incumbents
        progress = Progress(self.generation, Phase(phase), self.rollouts_used, mean_cost, float(i.cost.min()),
                            float(i.success.mean()), i.cost.tolist(), i.success.tolist())
        self.history.append(progress)
        return progress

    def _roll_out(self, candidates: list[Candidate], evaluator: Evaluator) -> list[Rollout]:
        pc, to_end = self.policy_class, self.config.keep_in > 0  # without keep_in a catch ball may stop at t_m
        repaired = [pc.repair(c.weights) if c.repair else (c.weights, 0.0) for c in candidates]
        results = evaluator.evaluate([RolloutJob(self.targets[c.task], w, self.config.policy, to_end)
                                      for c, (w, _) in zip(candidates, repaired)])
        rollouts = []
        for c, (w, excess), result in zip(candidates, repaired, results):
            extra = keep_in_term(self.targets[c.task].spec, self.config.keep_in, result)
            j, objective = self.incumbents.record(c.task, w, result, extra)
            fitness = objective + excess + pc.weight_penalty(w, self.config.weight_decay)
            rollouts.append(Rollout(c, w, fitness, j, float(result.task_cost) if j is not None else float("inf"),
                                    self.incumbents.weights[c.task] is w))
        return rollouts

    def _account(self, costs: list[float | None]) -> float:
        """Charge a generation's rollouts to the budget; the mean J of those that ran."""
        ran = [j for j in costs if j is not None]
        self.rollouts_used += len(costs)
        self.failed_rollouts += len(costs) - len(ran)
        self.total_cost += float(np.sum(ran))
        self.generation += 1
        return float(np.mean(ran)) if ran else float("nan")

    def result(self) -> LearnResult:
        i = self.incumbents
        latent, from_default = self.method.latent_skills(), self.method.from_default()
        return LearnResult(np.array(i.weights), i.cost.copy(), i.success.copy(), self.total_cost, self.rollouts_used,
                           list(self.history), None if latent is None else latent.copy(), self.failed_rollouts,
                           i.in_cup.copy(), i.task_total_cost.copy(), i.task_rollouts.copy(),
                           np.zeros(len(self.targets), dtype=bool) if from_default is None else from_default.copy())

    def run(self, evaluator: Evaluator, checkpoint: str | Path | None = None, on_progress=None,
            should_stop=None) -> LearnResult:
        """Generations until the budget is used (or ``should_stop()``), checkpointing after each."""
        while not self.finished:
            if should_stop is not None and should_stop():
                break
            progress = self.step(evaluator)
            if checkpoint is not None:
                self.save(checkpoint)
            if on_progress is not None and progress is not None:
                on_progress(progress)
        self.settle_in_cup(evaluator)
        return self.result()

    def settle_in_cup(self, evaluator: Evaluator) -> None:
        """Each incumbent whose episode stopped its ball at t_m is rolled out once more to the end, for ``in_cup``
        (what the run reports, never what it learns from: not charged, not in the costs; the episode is
        deterministic, so it is the incumbent's own episode with its ball simulated on)."""
        unknown = np.flatnonzero(~self.incumbents.in_cup_known)
        if unknown.size:
            results = evaluator.evaluate([RolloutJob(self.targets[t], self.incumbents.weights[t], self.config.policy)
                                          for t in unknown])
            for t, result in zip(unknown, results):
                self.incumbents.note_in_cup(t, result)

    def save(self, path: str | Path) -> None:
        """Checkpoint the whole run (atomically: a kill mid-write leaves the previous checkpoint)."""
        state = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "run": self}
        atomic_write_bytes(path, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))

    @staticmethod
    def load(path: str | Path) -> LearningRun:
        """A checkpoint of this format version; any other is refused with the reason."""
        try:
            with open(path, "rb") as f:
                state = pickle.load(f)
        except (AttributeError, ModuleNotFoundError, ImportError) as error:
            raise ValueError(f"{path} is a checkpoint of an older tbtl (format version 1, the single-class learner): "
                             f"it cannot resume here ({error}); remove it to start the run again") from None
        except pickle.UnpicklingError as error:
            raise ValueError(f"{path} is not a tbtl learning-run checkpoint ({error})") from None
        if not (isinstance(state, dict) and state.get("format") == CHECKPOINT_FORMAT):
            raise ValueError(f"{path} is not a tbtl learning-run checkpoint")
        if state.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"{path} is a checkpoint of format version {state.get('version')}; this tbtl reads "
                             f"version {CHECKPOINT_VERSION}: remove it to start the run again")
        return state["run"]
