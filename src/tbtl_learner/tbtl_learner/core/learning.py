"""Policy search with pycma: single-task, multi-task through shared latent skills, and transfer.

One learner, :class:`TransferLearner`, learns T target tasks of a family within a budget of
rollouts, by one of the methods of paper Sec. 4.2:

* ``scratch``: per task, CMA-ES on W from the default policy (Theta = 0, default PD gains);
* ``direct``: per task, CMA-ES on W from a randomly chosen learned source policy (warm start);
* ``matrix``: the source policies as a DA x P matrix, its SVD, ``W_t = B s_t`` with the top-K
  left singular vectors scaled by their singular values as B; shares knowledge across tasks only;
* ``tensor``: Algorithm 1: latent skills ``L = G x1 U1 x2 U2`` (D x A x K) of the Tucker-factorised
  sources, ``W_t = L x3 s_t``, s_t initialised from one random source's row of U3;
* ``latent``: the same structure from a random L and random s (multi-task RL from scratch,
  the first stage of a curriculum);
* ``pg_ella``: ELLA as PG-ELLA (Ammar et al. 2014) adapts it to policy search, on CMA-ES: rounds of
  per-task CMA-ES on W (``s_generations`` generations) from ``L s_t``; after each round every task's
  solution (its ES mean) is sparse-coded in the shared basis L (L1 around the task's own solution,
  weighted by the ES's curvature) and L is updated in closed form over the sources and the targets
  (:mod:`tbtl_learner.core.ella`); L starts from the sources;
* ``shaped`` (ours): first, for ``tensor_share`` of the budget, Tensor (with ``s_init="best"``:
  Tensor-best), then per task CMA-ES on the full W (as direct) from the task's incumbent, its
  initial covariance shaped by the latent skills learned so far: steps in their span (search units)
  at ``sigma_w``, steps outside it at ``complement_scale * sigma_w``, so exploration favours the
  latent skills without being confined to them (``tensor_share`` 0: the W search at once, from each
  target's best source); with ``guard`` the default policy (Scratch's start) joins the pick, and a
  target on which it does the task better than every source is searched by that W search from it
  from the next generation on, no transfer (a guard against negative transfer); SHAPED_OPTIONS are the tuned options;
  with ``focus_unsolved`` (ours) the per-task W searches of tasks whose
  incumbent succeeds pause while another task's does not, so a generation's rollouts go to the unsolved tasks
  (from ``focus_from`` of the budget on); with ``share_solved`` (ours) a task's incumbent, once it succeeds, is
  rolled out once on each task that does not succeed yet, and a task on which it does better than that task's
  incumbent restarts its W search from it (transfer between the targets of one run); with ``hedge_starts`` (ours)
  every second target starts from a random source (Algorithm 1's start) instead of its pick, so that a run whose
  pick misleads has starts elsewhere, whose successes share_solved then hands on; with ``escape`` (ours)
  ``"unsolved"`` a W search that starts at the switch from the Tensor stage, or restarts from an offer, from an
  incumbent that fails explores W isotropically at ``escape_sigma`` (no shape: the latent skills did not lead to
  the task), with ``"none_solved"`` only in a run where no task succeeds at the switch, and with
  ``escape_unrewarded`` also, in any run, a failing catch task whose incumbent earns under that share of the catch
  reward b (the latent skills led it nowhere near the cup); with ``settle`` (ours) a task's W search, once its
  incumbent succeeds, restarts from it at ``settle * sigma_w``, so a solved task explores less, and with
  ``settle_stage`` a task solved in the Tensor stage (at the pick or later) leaves it at once for that search; with
  ``guard_sigma`` a target the default won is searched isotropically at that sigma0 (as Scratch searches);
* ``mtl``: constructive multi-task learning of the *source* tasks (Sec. 3.3): the factors G, U1,
  U2, U3 of their Tucker factorisation (initialised by HOSVD) are searched together, every
  candidate multiplied out (Eq. 5) and rolled out on every task, with L1 on U3 and L2 on the
  others (``mtl_l1``, ``mtl_l2``); here the targets are the sources' own tasks.

For matrix, tensor and latent, the learner alternates (Algorithm 1): a phase of CMA-ES on every
s_t with the basis fixed (one ES per task), then a phase of CMA-ES on the shared basis with every
s_t fixed (one ES whose candidates are scored on all tasks: multi-task learning through the shared
L). Every method is charged the same way: one rollout of one task is one unit of budget, and every
run spends its budget exactly: the last generation is cut to the rollouts that are left.
With ``s_init="best"`` (ours; the paper starts from a random source) direct, matrix and tensor
first spend one generation rolling out every source on every target and start each target from
the source that did best on it.

The policy class (``config.policy``; :mod:`tbtl_learner.core.policy_classes`) is the paper's RBF+PD
network by default, or one of the Sec. 4.3 competitors (ELLA, RBF-ELLA, FCNN). Search spaces are
scaled so that one sigma fits all parameters (TASK_NOTES.md, item 3): W is searched as
``W0 + row_scales * x`` (RBF+PD: Theta in units of 0.1 m, kp of 100, kd of 10); s in units of the
spread of the sources' task weights; L in units of ``row_scales / rms(s)``. RBF+PD gains are kept
stable by repair: every rollout uses W with kp and kd clipped into their stable ranges, and the
fitness adds the squared clipped excess (in scale units). The fitness also adds
``weight_decay * |(W - W_default) / row_scales|^2`` (the paper's L2 on the output weights), the same
for every method; reported costs are the paper's J alone: a rollout that fails (a fault, a NaN
cost) gets ``FAILED_COST`` in the fitness and is counted in ``failed_rollouts``, not in ``total_cost``.

The learner is a state machine whose :meth:`~TransferLearner.step` runs one generation; it pickles
(pycma's ES objects included) so a run checkpoints every generation and a resumed run ends with
the same result as an uninterrupted one.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import cma
import numpy as np

from tbtl_learner.core.artifacts import atomic_write_bytes
from tbtl_learner.core.ella import initial_basis, sparse_code, update_basis
from tbtl_learner.core.evaluation import Evaluator, RolloutJob
from tbtl_learner.core.latent_skills import LatentSkills, TuckerFactors, contract, factorise, stack_policies
from tbtl_learner.core.policy_classes import PolicyClass, policy_class
from tbtl_sim.core.tasks import TaskVariant

METHODS = ("scratch", "direct", "matrix", "tensor", "latent", "mtl", "pg_ella", "shaped")
FAILED_COST = 1e6  # the fitness of a rollout that could not be run or scored: counted, never silently scored
# Shaped (ours) as the study, the learner node and the main job run it: its options, tuned on the held-out
# seeds 0-1 on all 16 pairs (results/tuning/shaped_latent_seeds_0_1/README.md; the guard:
# results/tuning/shaped_guard_seeds_0_1/README.md; focus_unsolved from the switch to the W search on:
# results/tuning/shaped_focus_seeds_0_1/README.md; share_solved: results/tuning/shaped_share_seeds_0_1/README.md;
# hedge_starts: results/tuning/shaped_hedge_seeds_0_1/README.md; escape none_solved at escape_sigma 3, on seeds 0, 1
# and 7-11: results/tuning/shaped_escape_seeds_7_11/README.md; escape_unrewarded 0.5 on the same seeds:
# results/tuning/shaped_unrewarded_seeds_0_1_7_11/README.md; settle 0.1 with settle_stage, the pick raced (pick_race
# 4) on reach targets only, and a Tensor stage of a quarter of the budget, judged by issue 14's cost goal itself
# against the paper's four methods on seeds 0, 1 and 7-11: results/tuning/shaped_cost_goal_seeds_0_1_7_11/README.md).
SHAPED_OPTIONS = {"s_init": "best", "tensor_share": 0.25, "sigma_w": 0.5, "guard": True, "focus_unsolved": True,
                  "share_solved": True, "hedge_starts": True, "escape": "none_solved", "escape_sigma": 3.0,
                  "escape_unrewarded": 0.5, "settle": 0.1, "settle_stage": True, "pick_race": 4,
                  "race_smooth_only": True}


class GaussianSampler:
    """``randn(*shape)`` for pycma from a seeded ``numpy.random.Generator`` (picklable)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


@dataclass
class LearnConfig:
    """Configuration of one learning run (cleanrl style: one dataclass)."""

    method: str = "tensor"  # METHODS: scratch | direct | matrix | tensor | latent | mtl | pg_ella | shaped
    policy: str = "rbf_pd"  # the policy class searched (tbtl_learner.core.policy_classes)
    budget: int = 2000  # rollouts, all tasks together
    seed: int = 0
    rank: int = 8  # K, latent skills (matrix: singular vectors)
    sigma_w: float = 1.0  # CMA-ES sigma0 on W (scratch, direct), in row-scale units
    sigma_s: float = 0.5  # sigma0 on s, in units of the sources' spread of task weights
    sigma_l: float = 0.2  # sigma0 on the basis L, in units of row_scales / rms(s)
    s_generations: int = 6  # generations of a phase on s
    l_generations: int = 3  # generations of a phase on L
    s_init: str = "random"  # matrix/tensor/direct: "random" source (Algorithm 1) or the "best" source per target;
    # direct also "own": target t starts from source t (refining sources on their own tasks);
    # direct and shaped also "given": from the start_weights handed to the learner (e.g. contextual weights; several
    # per target are tried in rounds while the target fails)
    weight_decay: float = 1e-3
    latent_init_scale: float = 0.3  # latent: std of the random L, in row-scale units
    sigma_f: float = 0.1  # mtl: sigma0 on the factors, in units of each factor's initial spread
    mtl_l1: float = 1e-2  # mtl: weight of |U3|_1
    mtl_l2: float = 1e-3  # mtl: weight of |G|^2 + |U1|^2 + |U2|^2
    keep_in: float = 0.0  # ours: weight of the catch term at the episode's end in the fitness (0: the paper's cost)
    complement_scale: float = 0.3  # shaped (ours): exploration outside the latent skills' span, relative to inside
    tensor_share: float = 0.0  # shaped (ours): share of the budget spent as Tensor(-best) before the full W
    guard: bool = False  # shaped (ours): the default policy joins the pick; a target it wins is searched from it in W
    focus_unsolved: bool = False  # ours: per-task W searches pause on tasks already solved while others are not
    focus_from: float = 0.0  # ours: share of the budget used before focus_unsolved applies
    share_solved: bool = False  # ours: a solved task's incumbent is tried on each unsolved task, restarting its W search
    hedge_starts: bool = False  # ours, s_init=best: every second target starts from a random source, not its pick
    pick_race: int = 0  # ours, s_init=best: 0 tries every source on every target; k >= 1 races them: each source on
    # one target (round robin; the guard's default on all), then the k best of that round on the other targets
    escape: str = "off"  # ours: "unsolved": a W search (re)started after the Tensor stage from a failing incumbent
    # explores W isotropically; "none_solved": the same, only in a run where no task succeeds at the switch
    escape_sigma: float = 1.0  # ours, escape: that search's sigma0 (Scratch's and Direct's sigma_w)
    escape_unrewarded: float = 0.0  # ours, escape: also a failing catch task whose incumbent's catch term earns under
    # this share of the family's reward b (0: none), in any run
    settle: float = 0.0  # ours: a task's W search, once its incumbent succeeds, (re)starts from it at settle * sigma_w
    # (0: off): a solved task explores less, so its later rollouts cost about what its incumbent costs
    settle_stage: bool = False  # ours, settle: a task of the Tensor stage whose incumbent succeeds leaves the stage
    # for a W search from it at settle * sigma_w (beside the stage, as a guarded target's)
    guard_sigma: float = 0.0  # ours, guard: a target the default won is searched isotropically at this sigma0, as
    # Scratch searches (0: the shaped search at sigma_w); settle still applies once it succeeds
    race_smooth_only: bool = False  # ours, pick_race: race the pick only on targets with no catch term (reach), where a
    # source's cost on one target says something about the others; catch targets get the full pick

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; expected one of {', '.join(METHODS)}")
        if self.budget < 1:
            raise ValueError(f"budget must be >= 1 rollout, got {self.budget}")
        if self.rank < 1:
            raise ValueError(f"rank must be >= 1, got {self.rank}")
        policy_class(self.policy)  # raises on an unknown class
        if self.s_init not in ("random", "best", "own", "given"):
            raise ValueError(f"s_init must be random, best, own or given, got {self.s_init!r}")
        if self.s_init in ("own", "given") and self.method not in ("direct", "shaped"):
            raise ValueError(f"s_init={self.s_init} is for direct and shaped (a start policy per target), "
                             f"not {self.method}")
        if not 0.0 <= self.tensor_share < 1.0:
            raise ValueError(f"tensor_share must be in [0, 1), got {self.tensor_share}")
        if self.s_init == "given" and self.tensor_share > 0:
            raise ValueError("s_init=given starts the W search from given policies; it takes no Tensor stage "
                             f"(tensor_share {self.tensor_share})")
        if self.guard and (self.method != "shaped" or self.s_init != "best"):
            raise ValueError(f"guard is an option of shaped with s_init=best (the pick), not {self.method} with "
                             f"s_init={self.s_init}")
        if self.focus_unsolved and self.method not in ("scratch", "direct", "shaped"):
            raise ValueError(f"focus_unsolved pauses per-task W searches (scratch, direct, shaped), not {self.method}")
        if self.pick_race < 0 or (self.pick_race and self.s_init != "best"):
            raise ValueError(f"pick_race is a number of sources >= 0 for s_init=best's pick, got {self.pick_race} "
                             f"with s_init={self.s_init}")
        if self.hedge_starts and self.s_init != "best":
            raise ValueError(f"hedge_starts replaces some picks of s_init=best, not s_init={self.s_init}")
        if self.escape not in ("off", "unsolved", "none_solved"):
            raise ValueError(f"escape must be off, unsolved or none_solved, got {self.escape!r}")
        if not 0.0 <= self.escape_unrewarded <= 1.0:
            raise ValueError(f"escape_unrewarded is a share of the catch reward in [0, 1], got {self.escape_unrewarded}")
        if self.escape_unrewarded and self.escape == "off":
            raise ValueError("escape_unrewarded refines escape: set escape to unsolved or none_solved")
        if self.escape != "off" and not (self.method == "shaped" and self.tensor_share > 0):
            raise ValueError("escape acts at the switch from Tensor's stage to the W search (shaped with "
                             f"tensor_share > 0), not {self.method} with tensor_share {self.tensor_share}")
        if not 0.0 <= self.settle <= 1.0 or (self.settle and self.method not in ("scratch", "direct", "shaped")):
            raise ValueError(f"settle is a share of sigma_w in [0, 1] for the per-task W searches (scratch, direct, "
                             f"shaped), got {self.settle} with {self.method}")
        if self.settle_stage and not (self.settle and self.method == "shaped" and self.tensor_share > 0):
            raise ValueError("settle_stage settles the Tensor stage's solved tasks: set settle, with shaped and "
                             f"tensor_share > 0 (got settle {self.settle}, {self.method}, tensor_share {self.tensor_share})")
        if self.guard_sigma < 0 or (self.guard_sigma and not self.guard):
            raise ValueError(f"guard_sigma is a sigma0 >= 0 for the guard's targets: set guard (got {self.guard_sigma})")
        if self.race_smooth_only and not self.pick_race:
            raise ValueError("race_smooth_only limits pick_race: set pick_race >= 1")
        if self.share_solved and self.method not in ("scratch", "direct", "shaped"):
            raise ValueError(f"share_solved restarts per-task W searches (scratch, direct, shaped), not {self.method}")
        if not 0.0 <= self.focus_from < 1.0 or (self.focus_from and not self.focus_unsolved):
            raise ValueError(f"focus_from is a share of the budget in [0, 1) for focus_unsolved, got {self.focus_from} "
                             f"(focus_unsolved {self.focus_unsolved})")
        if not self.complement_scale > 0:
            raise ValueError(f"complement_scale must be > 0, got {self.complement_scale}")
        for name in ("sigma_w", "sigma_s", "sigma_l", "escape_sigma"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")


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
    failed_rollouts: int = 0  # rollouts that could not be run or scored (a fault, a NaN cost): FAILED_COST in the fitness
    in_cup_at_end: np.ndarray | None = None  # (T,) bool: the catch families' ball inside the cup when each best episode ended
    task_total_cost: np.ndarray | None = None  # (T,) the part of total_cost spent on each task's rollouts
    task_rollouts: np.ndarray | None = None  # (T,) the rollouts of each task (they sum to rollouts_used)
    from_default: np.ndarray | None = None  # (T,) bool: shaped with guard: the targets searched from the default policy

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success))


class TransferLearner:
    """Learns ``targets`` by ``config.method``; ``sources`` is needed by direct, matrix and tensor;
    ``start_weights`` by ``s_init="given"``: T x D x A, or T x n x D x A (n starts per target: the first of each
    target rolled out first, then in rounds of one rollout the next start of each target that still fails; its
    W search from the best it tried)."""

    def __init__(self, targets: list[TaskVariant], config: LearnConfig, sources: LatentSkills | None = None,
                 start_weights: np.ndarray | None = None) -> None:
        if not targets:
            raise ValueError("at least one target task is needed")
        if config.method in ("direct", "matrix", "tensor", "mtl", "pg_ella", "shaped") and sources is None:
            raise ValueError(f"method {config.method} needs source policies / latent skills")
        self.targets = list(targets)
        self.config = config
        pc = self.policy_class
        if sources is not None and np.asarray(sources.source_weights).shape[1:] != pc.shape:
            raise ValueError(f"source policies of shape {np.asarray(sources.source_weights).shape[1:]} are not "
                             f"{config.policy} policies ({pc.shape})")
        self.rng = np.random.default_rng(config.seed)
        self._es_count = 0
        T = len(self.targets)
        self.best_cost = np.full(T, np.inf)
        self.best_objective = np.full(T, np.inf)  # J plus the keep-in term (ours; equal to J without it)
        self.best_weights = [pc.default.copy() for _ in range(T)]
        self.best_success = np.zeros(T, dtype=bool)
        self.best_in_cup = np.zeros(T, dtype=bool)
        # each incumbent's best_in_cup was simulated (its ball to the episode's end); see settle_in_cup
        self.in_cup_known = np.ones(T, dtype=bool)
        # the fitness needs the ball at the end only with keep_in: else a catch family's ball may stop at t_m
        self._to_end = config.keep_in > 0
        self.best_task_cost = np.full(T, np.nan)  # the task cost (catch term) of each incumbent
        self.total_cost = 0.0
        self.task_total_cost = np.zeros(T)  # the part of total_cost spent on each task's rollouts
        self.task_rollouts = np.zeros(T, dtype=int)
        self.failed_rollouts = 0
        self.rollouts_used = 0
        self.generation = 0
        self.history: list[Progress] = []
        self.latent: np.ndarray | None = None
        self.task_weights: np.ndarray | None = None
        coefficients = None
        # shaped with tensor_share: Tensor's alternation on s and L first, then the full W
        self._tensor_stage = config.method == "shaped" and config.tensor_share > 0
        # shaped with guard: the targets the default policy won at the pick, each with its own W search from
        # it (self._own_es) that runs beside the Tensor stage of the others
        self.from_default = np.zeros(T, dtype=bool)
        self._own_es: dict[int, cma.CMAEvolutionStrategy] = {}
        self._s_tasks = list(range(T))  # the tasks of the Tensor stage's s and L phases
        self._offered: set[tuple[int, int]] = set()  # share_solved: (solved task, unsolved task) already tried
        self._isotropic: set[int] = set()  # escape: the tasks whose W search is isotropic at escape_sigma
        self._escaping = False  # escape: this run's failing searches escape the shape (decided at the switch)
        if config.method == "mtl":
            if len(sources.source_weights) != T:
                raise ValueError(f"mtl learns the sources' own {len(sources.source_weights)} tasks; got {T} targets")
            factors = factorise(stack_policies(np.asarray(sources.source_weights) / pc.row_scales), tuple(
                sources.metadata.get("ranks", (min(pc.rows, 2 * min(config.rank, T)), 2, min(config.rank, T)))),
                config.seed)  # in search units, as the sources' latent skills (latent_skills.extract_latent_skills)
            self.factor_shapes = [factors.core.shape] + [f.shape for f in factors.factors]
            self.f_reference = np.concatenate([factors.core.ravel()] + [f.ravel() for f in factors.factors])
            self.f_scale = np.concatenate([np.full(int(np.prod(shape)), max(float(block.std()), 1e-3))
                                           for shape, block in zip(self.factor_shapes, [factors.core, *factors.factors])])
            self.phase = "f"
        elif config.method == "pg_ella":
            alphas = np.array([self._to_search(pc.repair(w)[0]) for w in sources.source_weights])
            self.ella_basis, codes = initial_basis(alphas, config.rank)
            self.ella_alphas, self.ella_codes = list(alphas), list(codes)  # the sources', then the targets'
            self.ella_gammas = [np.ones(alphas.shape[1]) for _ in alphas]
            picks = self.rng.integers(len(alphas), size=T)  # as Algorithm 1: a random source's code to start
            self.task_codes = codes[picks].copy()
            self.reference = [self._from_search(self.ella_basis @ s) for s in self.task_codes]
            self._ella_sigma = [config.sigma_w] * T
            self._ella_slot = [None] * T  # each target's index in ella_alphas once it has a solution
            self.phase = "w"
        elif config.method in ("scratch", "direct") or (config.method == "shaped" and not self._tensor_stage):
            if config.method == "shaped":
                self.shape = self._exploration_shape(sources.latent)
            if config.method == "scratch":
                self.reference = [pc.default.copy() for _ in range(T)]
            else:
                if config.s_init == "own" and len(sources.source_weights) != T:
                    raise ValueError(f"s_init=own needs one source per target; got {len(sources.source_weights)} "
                                     f"sources for {T} targets")
                if config.s_init == "given":
                    shape = None if start_weights is None else np.shape(start_weights)
                    if shape not in ((T, *pc.shape),) and not (shape and len(shape) == 4 and shape[0] == T
                                                                and shape[1] >= 1 and shape[2:] == pc.shape):
                        raise ValueError(f"s_init=given needs start_weights of shape {(T, *pc.shape)} or (T, n, "
                                         f"{', '.join(map(str, pc.shape))}) with T = {T}, got {shape}")
                    given = np.asarray(start_weights, dtype=float).reshape(T, -1, *pc.shape)
                    self._given_starts = [[pc.repair(w)[0] for w in task] for task in given]
                    starts = given[:, 0]
                else:
                    picks = (np.arange(T) if config.s_init == "own"
                             else self.rng.integers(len(sources.source_weights), size=T))
                    starts = np.asarray(sources.source_weights)[picks]
                self.reference = [pc.repair(w)[0] for w in starts]
            self.phase = "w"
        else:
            self.latent, coefficients = self._initial_basis(sources)
            k = self.latent.shape[2]
            if config.method == "latent":
                self.s_scale = np.full(k, 0.3)
                self.task_weights = self.rng.normal(1.0, 0.3, (T, k))  # around 1: the gain rows of L average in
            else:
                self.s_scale = np.maximum(coefficients.std(axis=0), 1e-6)
                picks = self.rng.integers(len(coefficients), size=T)  # Algorithm 1: s from one random source
                self.task_weights = coefficients[picks].copy()
            self.phase = "s"
            self.reference = [pc.default.copy() for _ in range(T)]  # for the W searches of tasks that leave the stage
        self._phase_generations = 0
        self._es_s: list[cma.CMAEvolutionStrategy] | None = None
        self._es_l: list[cma.CMAEvolutionStrategy] | None = None
        self._next_phase = self.phase
        if config.s_init == "best" and config.method in ("direct", "matrix", "tensor", "shaped"):
            # One generation that tries every source on every target and starts each target from its best.
            on_w = config.method == "direct" or (config.method == "shaped" and not self._tensor_stage)
            choices = self._source_policies(sources) if on_w else [contract(self.latent, s) for s in coefficients]
            self._choices = [list(choices) + ([pc.default.copy()] if config.guard else []) for _ in range(T)]
            self._picked = np.asarray(choices if on_w else coefficients)
            self._pick_columns = [list(range(len(c))) for c in self._choices]
            if self._racing:  # round 1 of the race: source c on target c mod T, the guard's default on every one
                self._pick_columns = [[c for c in range(len(choices)) if c % T == t] + ([len(choices)] if config.guard
                                                                                          else []) for t in range(T)]
            self.phase = "pick"
        elif config.s_init == "given":
            # Rounds of one rollout per target: each target's first given start, then, while it fails, its next
            # (_next_given_round); its W search starts from the best of those it tried.
            self._choices = [[w] for w in self.reference]
            self._pick_columns = [[0] for _ in range(T)]
            self._given_tried = [[] for _ in range(T)]  # (pick fitness, start) of each start rolled out
            self._given_round = 0
            self._picked = None
            self.phase = "pick"
        self._pick_fitness: np.ndarray | None = None  # the pick's penalised costs, T x choices (inf: not tried)
        self._pick_task_costs: np.ndarray | None = None
        self._start_phase()
        if self.phase == "pick" and self._generation_size() > config.budget:
            raise ValueError(f"a budget of {config.budget} rollouts is less than the {self._generation_size()} "
                             f"rollouts of s_init={config.s_init}'s first generation ({len(self._choices[0])} "
                             f"start(s) x {T} target(s)); give at least that many")

    def _source_policies(self, sources: LatentSkills) -> np.ndarray:
        """direct: the source policies (repaired) a target may start from."""
        return np.array([self.policy_class.repair(w)[0] for w in sources.source_weights])

    @property
    def _racing(self) -> bool:
        """pick_race: this run's pick races the sources (with race_smooth_only, only on targets with no catch term)."""
        cfg = self.config
        return bool(cfg.pick_race) and not (cfg.race_smooth_only and any(target.spec.b1 for target in self.targets))

    @property
    def policy_class(self) -> PolicyClass:
        return policy_class(self.config.policy)

    # ------------------------------------------------------------------ bases
    def _initial_basis(self, sources: LatentSkills | None) -> tuple[np.ndarray, np.ndarray | None]:
        cfg = self.config
        if cfg.method in ("tensor", "shaped"):
            return np.array(sources.latent), np.array(sources.source_task_weights)
        if cfg.method == "matrix":
            scales = self.policy_class.row_scales
            w = np.asarray(sources.source_weights) / scales  # P x D x A, in search units like the tensor's
            p, d, a = w.shape
            u, sing, vt = np.linalg.svd(w.reshape(p, d * a).T, full_matrices=False)  # DA x P
            k = min(cfg.rank, p)
            basis = (u[:, :k] * sing[:k]).reshape(d, a, k) * scales[:, :, None]
            return basis, vt[:k].T.copy()  # P x K: W_p ~ basis x3 vt[:, p]
        # latent: random slices around ones that sum to the default policy (s starts around 1)
        k = cfg.rank
        pc = self.policy_class
        basis = self.rng.normal(0.0, cfg.latent_init_scale, (*pc.shape, k)) * pc.row_scales[:, :, None]
        basis += pc.default[:, :, None] / k
        return basis, None

    # ------------------------------------------------------------------ phases
    def _new_es(self, x0: np.ndarray, sigma0: float, diagonal: bool = False) -> cma.CMAEvolutionStrategy:
        self._es_count += 1
        seed = int(self.config.seed * 10_007 + self._es_count)
        # Each ES samples from a generator of its own, which pickles with it: a checkpoint then holds
        # the whole random state (pycma's default draws from numpy's global generator, which does not).
        options = {"seed": seed, "verbose": -9, "randn": GaussianSampler(seed)}
        if diagonal:
            options["CMA_diagonal"] = True
        return cma.CMAEvolutionStrategy(np.asarray(x0, dtype=float), sigma0, options)

    def _start_phase(self) -> None:
        """Make the phase's ES the current one. The ES of s (one per task) and of L each live across
        phases: a phase resumes its ES where it stopped, in coordinates fixed at its creation."""
        cfg = self.config
        T = len(self.targets)
        if self.phase == "pick":
            self.es = []
        elif self.phase == "f":
            self.es = [self._new_es(np.zeros(self.f_reference.size), cfg.sigma_f, diagonal=True)]
        elif self.phase == "w":  # a guarded target's W search goes on
            sigmas = self._ella_sigma if cfg.method == "pg_ella" else [self._w_sigma(t) for t in range(T)]
            self.es = [self._own_es[t] if t in self._own_es else self._new_w_search(sigma) for t, sigma in enumerate(sigmas)]
        elif self.phase == "s":
            if self._es_s is None:
                self.s_reference = self.task_weights.copy()
                self._es_s = [self._new_es(np.zeros(len(self.s_scale)), cfg.sigma_s) for _ in self._s_tasks]
            self.es = self._es_s
        else:
            if self._es_l is None:
                self.l_reference = self.latent.copy()
                rms = math.sqrt(float(np.mean(self.task_weights**2))) or 1.0
                self.l_scale = np.broadcast_to(self.policy_class.row_scales[:, :, None] / rms, self.latent.shape).copy()
                self._es_l = [self._new_es(np.zeros(self.latent.size), cfg.sigma_l, diagonal=True)]
            self.es = self._es_l
        self._phase_generations = 0

    def _new_w_search(self, sigma0: float) -> cma.CMAEvolutionStrategy:
        """A per-task W search: CMA-ES on a W step from the task's reference (search units), at sigma0."""
        return self._new_es(np.zeros(self.policy_class.rows * 2), sigma0)

    def _w_sigma(self, t: int) -> float:
        """sigma0 of task t's W search: escape_sigma where escape made it isotropic, settle * sigma_w where settle
        is on and its incumbent succeeds, guard_sigma where the default won its pick, else sigma_w."""
        cfg = self.config
        if t in self._isotropic:
            return cfg.escape_sigma
        if cfg.settle and self.best_success[t]:
            return cfg.settle * cfg.sigma_w
        return cfg.guard_sigma if self._unshaped(t) else cfg.sigma_w

    def _unshaped(self, t: int) -> bool:
        """guard_sigma: the default won task t's pick (the sources do not help it), so its W search is isotropic."""
        return bool(self.config.guard_sigma and self.from_default[t])

    def _to_search(self, w: np.ndarray) -> np.ndarray:
        """W (D x A) as a point of the W search space (actuator-major, in row-scale units from the default)."""
        pc = self.policy_class
        return ((np.asarray(w) - pc.default) / pc.row_scales).T.ravel()

    def _from_search(self, z: np.ndarray) -> np.ndarray:
        pc = self.policy_class
        return pc.default + pc.row_scales * np.asarray(z).reshape(2, pc.rows).T

    def _ella_round(self) -> None:
        """PG-ELLA (Ammar et al. 2014) on CMA-ES: each target's solution alpha_t is its ES mean and its
        curvature Gamma_t the inverse of the ES's variances (normalised to mean 1: the directions the
        search narrowed are the steep ones); s_t is the lasso code of alpha_t in L (L1 around the task's
        own solution), L is ELLA's closed-form update over the sources and the targets, and each target's
        next round of CMA-ES starts from L s_t at the sigma its last one ended with."""
        for t, es in enumerate(self.es):
            alpha = self._to_search(self.reference[t]) + np.asarray(es.mean)
            gamma = 1.0 / np.maximum(es.sigma**2 * np.asarray(es.sm.variances), 1e-12)
            gamma /= gamma.mean()
            self.task_codes[t] = sparse_code(alpha, self.ella_basis, gamma)
            if self._ella_slot[t] is None:
                self._ella_slot[t] = len(self.ella_alphas)
                self.ella_alphas.append(alpha)
                self.ella_gammas.append(gamma)
                self.ella_codes.append(self.task_codes[t])
            slot = self._ella_slot[t]
            self.ella_alphas[slot], self.ella_gammas[slot], self.ella_codes[slot] = alpha, gamma, self.task_codes[t]
            self._ella_sigma[t] = float(es.sigma)
        self.ella_basis = update_basis(self.ella_alphas, self.ella_gammas, self.ella_codes)
        self.reference = [self._from_search(self.ella_basis @ s) for s in self.task_codes]
        self._start_phase()

    def factors_of(self, x: np.ndarray) -> TuckerFactors:
        """mtl: the factors G, U1, U2, U3 of a search point."""
        flat = self.f_reference + self.f_scale * x
        blocks, start = [], 0
        for shape in self.factor_shapes:
            size = int(np.prod(shape))
            blocks.append(flat[start:start + size].reshape(shape))
            start += size
        return TuckerFactors(blocks[0], blocks[1:])

    def _factor_penalty(self, x: np.ndarray) -> float:
        f = self.factors_of(x)
        cfg = self.config
        return cfg.mtl_l1 * float(np.abs(f.factors[2]).sum()) + cfg.mtl_l2 * float(
            (f.core**2).sum() + (f.factors[0] ** 2).sum() + (f.factors[1] ** 2).sum())

    def _candidate_policies(self, x: np.ndarray, es_index: int) -> list[tuple[int, np.ndarray]]:
        """The (task, W) pairs a search point of ES ``es_index`` stands for in the current phase."""
        if self.phase == "f":
            tensor = self.factors_of(x).tensor() * self.policy_class.row_scales[:, :, None]  # Eq. (5), a slice per task
            return [(t, tensor[:, :, t]) for t in range(len(self.targets))]
        if es_index >= len(self.es):  # a guarded target's W search beside the Tensor stage
            return [self._w_candidate(sorted(self._own_es)[es_index - len(self.es)], x)]
        if self.phase == "l":
            latent = self.l_reference + self.l_scale * x.reshape(self.latent.shape)
            return [(t, contract(latent, self.task_weights[t])) for t in self._s_tasks]
        if self.phase == "s":
            t = self._s_tasks[es_index]
            return [(t, contract(self.latent, self.s_reference[t] + self.s_scale * x))]
        return [self._w_candidate(es_index, x)]

    def _w_candidate(self, t: int, x: np.ndarray) -> tuple[int, np.ndarray]:
        """Task t's W for a point x of its W search (shaped: x mapped through its exploration shape)."""
        pc = self.policy_class
        if self.config.method == "shaped" and t not in self._isotropic and not self._unshaped(t):
            x = (self._own_shape if t in self._own_es else self.shape) @ x
        return t, self.reference[t] + pc.row_scales * x.reshape(2, pc.rows).T

    def _searches(self) -> list[cma.CMAEvolutionStrategy]:
        """This generation's ES: the phase's, then (beside the Tensor stage) each guarded target's W search."""
        if self.phase in ("s", "l"):
            return self.es + [self._own_es[t] for t in sorted(self._own_es)]
        return self.es

    def _active_searches(self, count: int) -> set[int]:
        """The searches that run this generation: all, or with ``focus_unsolved`` in the W phase (one ES per task),
        from ``focus_from`` of the budget on, only those of the tasks whose incumbent does not yet succeed, until
        every task does."""
        cfg = self.config
        if (cfg.focus_unsolved and self.phase == "w" and self.rollouts_used >= cfg.focus_from * cfg.budget
                and not self.best_success.all()):
            return {t for t in range(count) if not self.best_success[t]}
        return set(range(count))

    def _exploration_shape(self, latent: np.ndarray) -> np.ndarray:
        """shaped (ours): the map B of a search point y to a W step in search units, x = B y, so that
        CMA-ES's initial covariance sigma_w^2 B^2 explores the span of the sources' latent skills (in
        search units) at full scale and its complement at ``complement_scale``: it favours the latent
        skills without being confined to them (y is a W step in every other respect)."""
        pc = self.policy_class
        latent = np.asarray(latent) / pc.row_scales[:, :, None]  # D x A x K, search units
        skills = np.stack([latent[:, :, k].T.ravel() for k in range(latent.shape[2])], axis=1)  # (A D) x K
        u, singular, _ = np.linalg.svd(skills, full_matrices=False)
        span = u[:, singular > 1e-9 * singular.max()]
        inside = span @ span.T
        return inside + self.config.complement_scale * (np.eye(len(inside)) - inside)

    def _generation_size(self) -> int:
        if self.phase == "pick":
            return sum(len(columns) for columns in self._pick_columns)
        beside = sum(es.popsize for es in self._searches()[len(self.es):])
        if self.phase in ("l", "f"):
            return self.es[0].popsize * len(self._s_tasks if self.phase == "l" else self.targets) + beside
        return sum(es.popsize for es in self.es) + beside

    @property
    def finished(self) -> bool:
        return self.rollouts_used >= self.config.budget

    # ------------------------------------------------------------------ one generation
    def step(self, evaluator: Evaluator) -> Progress | None:
        """Run one generation (every ES of the phase asks, all rollouts in one batch, every ES tells)."""
        if self.finished:
            return None
        cfg = self.config
        pc = self.policy_class
        if self.phase == "pick":
            return self._pick(evaluator)
        searches = self._searches()
        active = self._active_searches(len(searches))
        asked = [es.ask() if e in active else [] for e, es in enumerate(searches)]
        jobs, owners = [], []  # owners: (es index, candidate index, task)
        fitness_offsets: dict[tuple[int, int], float] = {}
        for e, candidates in enumerate(asked):
            for c, x in enumerate(candidates):
                if self.phase == "f":
                    fitness_offsets[(e, c)] = self._factor_penalty(np.asarray(x))
                for t, raw in self._candidate_policies(np.asarray(x), e):
                    w, excess = pc.repair(raw)
                    jobs.append(RolloutJob(self.targets[t], w, cfg.policy, self._to_end))
                    owners.append((e, c, t, w, excess))
        offers = self._offers()
        for u, t in offers:  # after the searches' candidates: an offer that wins restarts the search it beats
            jobs.append(RolloutJob(self.targets[t], self.best_weights[u], cfg.policy, self._to_end))
            owners.append((None, -1, t, self.best_weights[u], 0.0))
        remaining = cfg.budget - self.rollouts_used
        last = len(jobs) > remaining
        if last:
            # Equal budgets to the rollout: the last generation is cut to what is left, its candidates
            # taken in turn from every ES (so every task gets some; offers first); it only updates the incumbents.
            keep = sorted(range(len(jobs)), key=lambda i: (owners[i][1], owners[i][0] or 0))[:remaining]
            keep.sort()
            jobs, owners = [jobs[i] for i in keep], [owners[i] for i in keep]
        results = evaluator.evaluate(jobs)
        was_solved = self.best_success.copy()
        fitness = [np.zeros(len(c)) for c in asked]
        for (e, c), offset in fitness_offsets.items():
            fitness[e][c] += offset
        costs, won = [], []
        for (e, c, t, w, excess), result in zip(owners, results):
            j, objective = self._record(t, w, result)
            costs.append(j)
            if e is None:  # an offer: it won if _record made its very array task t's incumbent
                won += [t] if self.best_weights[t] is w else []
            else:
                fitness[e][c] += objective + excess + pc.weight_penalty(w, cfg.weight_decay)
        if not last:
            for es, candidates, f in zip(searches, asked, fitness):
                if candidates:
                    es.tell(candidates, f.tolist())
        if cfg.settle:  # a task solved in this generation searches on from its incumbent (its W search, if it has one)
            won += [int(t) for t in np.flatnonzero(self.best_success & ~was_solved)
                    if t not in won and (self.phase == "w" or t in self._own_es)]
        for t in won:
            self._restart_w_search(t)
        mean_cost = self._account(costs)
        self._phase_generations += 1
        progress = Progress(self.generation, self.phase, self.rollouts_used, mean_cost,
                            float(self.best_cost.min()), float(self.best_success.mean()),
                            self.best_cost.tolist(), self.best_success.tolist())
        self.history.append(progress)
        self._maybe_switch_phase()
        return progress

    def _offers(self) -> list[tuple[int, int]]:
        """share_solved, in the W phase: (u, t) for each task u whose incumbent succeeds and each task t whose
        does not, not tried before; marked as tried."""
        if not (self.config.share_solved and self.phase == "w"):
            return []
        solved = np.flatnonzero(self.best_success)
        offers = [(int(u), int(t)) for t in np.flatnonzero(~self.best_success) for u in solved
                  if (int(u), int(t)) not in self._offered]
        self._offered.update(offers)
        return offers

    def _escapes(self, t: int) -> bool:
        """escape: task t's W search is isotropic at escape_sigma: its incumbent fails, and the run escapes
        (``escape``) or the incumbent earns under ``escape_unrewarded`` of its catch reward b."""
        if self.best_success[t]:
            return False
        spec, share = self.targets[t].spec, self.config.escape_unrewarded
        return self._escaping or bool(share and spec.b1 and self.best_task_cost[t] > -share * spec.b)

    def _restart_w_search(self, t: int) -> None:
        """Task t's W search starts again (a new ES) from its incumbent: an offer that beat it (share_solved), or with
        settle its first successful rollout, at :meth:`_w_sigma`; with escape isotropic at escape_sigma if that
        incumbent escapes (:meth:`_escapes`), else shaped."""
        self.reference[t] = self.best_weights[t].copy()
        if self.config.escape != "off":
            (self._isotropic.add if self._escapes(t) else self._isotropic.discard)(t)
        search = self._new_w_search(self._w_sigma(t))
        if self.phase == "w":
            self.es[t] = search
        if t in self._own_es:  # a guarded target's search, beside the Tensor stage or in the W phase
            self._own_es[t] = search

    def _keep_in_term(self, t: int, result) -> float:
        """Ours (``keep_in`` > 0): ``keep_in * min(b1 d_end^2 - b, 0)`` with d_end the ball's distance from
        the cup's inner centre when the episode ends: the catch term once more at the end, so a ball that
        is caught and stays in earns it twice. In the fitness only; reported costs stay the paper's J."""
        d = float(getattr(result, "end_distance", float("nan")))
        spec = self.targets[t].spec
        if not self.config.keep_in or not math.isfinite(d) or not spec.b1:
            return 0.0
        return self.config.keep_in * min(spec.b1 * d * d - spec.b, 0.0)

    def _record(self, t: int, w: np.ndarray, result) -> tuple[float | None, float]:
        """J of a rollout and the objective it is ranked by (J plus the keep-in term), the incumbent of task
        t updated; (None, FAILED_COST) for a rollout that failed (a fault, a NaN cost)."""
        j = float(result.cost)
        self.task_rollouts[t] += 1
        if not math.isfinite(j) or result.fault:
            return None, FAILED_COST
        self.task_total_cost[t] += j
        objective = j + self._keep_in_term(t, result)
        if objective < self.best_objective[t]:
            self.best_objective[t], self.best_cost[t] = objective, j
            self.best_weights[t], self.best_success[t] = w, bool(result.success)
            self._note_in_cup(t, result)
            self.best_task_cost[t] = float(result.task_cost)
        return j, objective

    def _note_in_cup(self, t: int, result) -> None:
        """Task t's incumbent's ball in the cup at the end, and whether that is known (its ball went to the end)."""
        self.best_in_cup[t] = bool(getattr(result, "in_cup_at_end", False))
        self.in_cup_known[t] = bool(getattr(result, "ball_to_end", True))

    def _account(self, costs: list[float | None]) -> float:
        """Charge a generation's rollouts to the budget; the mean J of those that ran."""
        ran = [j for j in costs if j is not None]
        self.rollouts_used += len(costs)
        self.failed_rollouts += len(costs) - len(ran)
        self.total_cost += float(np.sum(ran))
        self.generation += 1
        return float(np.mean(ran)) if ran else float("nan")

    def _pick(self, evaluator: Evaluator) -> Progress:
        """s_init = best: every source (its task weights, or its policy for direct) on every target (with pick_race,
        in two rounds: each source on one target, then the best pick_race of them on the others); each target
        starts from the source with the lowest penalised cost it was tried with. s_init = given: a round of the
        given starts, one rollout per target (the first round: every target's first start, its first incumbent)."""
        cfg = self.config
        pc = self.policy_class
        jobs, policies = [], []
        for t, (choices, columns) in enumerate(zip(self._choices, self._pick_columns)):
            for c in columns:
                w, excess = pc.repair(choices[c])
                policies.append((t, c, w, excess))
                jobs.append(RolloutJob(self.targets[t], w, cfg.policy, self._to_end))
        results = evaluator.evaluate(jobs)
        if self._pick_fitness is None:  # the pick's first round (given: each round's column 0, afresh)
            self._pick_fitness = np.full((len(self.targets), max(len(c) for c in self._choices)), np.inf)
            self._pick_task_costs = np.full_like(self._pick_fitness, np.inf)
        fitness, task_costs = self._pick_fitness, self._pick_task_costs
        costs = []
        for (t, c, w, excess), result in zip(policies, results):
            j, objective = self._record(t, w, result)
            costs.append(j)
            fitness[t, c] = objective + excess + pc.weight_penalty(w, cfg.weight_decay)
            if j is not None:
                task_costs[t, c] = float(result.task_cost)
            if self._picked is None:  # given
                self._given_tried[t].append((fitness[t, c], w))
        mean_cost = self._account(costs)
        progress = Progress(self.generation, "pick", self.rollouts_used, mean_cost,
                            float(self.best_cost.min()), float(self.best_success.mean()),
                            self.best_cost.tolist(), self.best_success.tolist())
        self.history.append(progress)
        if self._picked is not None and self._racing and self._next_race_round():
            return progress
        self._pick_fitness = None
        if cfg.guard:  # the last choice is the default policy: taken where it does the task better than every source
            # (its task cost, not only its fitness: where no source earns any catch reward, the default's lower
            # action cost alone would win, and the sources' reconstructions are still the better start)
            self.from_default = (fitness[:, -1] < fitness[:, :-1].min(axis=1)) & (
                task_costs[:, -1] < task_costs[:, :-1].min(axis=1))
            fitness[:, -1] = np.inf
        picks = fitness.argmin(axis=1)
        if cfg.hedge_starts:  # every second target from a random source (Algorithm 1's start) instead of its pick
            picks[1::2] = self.rng.integers(len(self._picked), size=len(picks[1::2]))
        on_w = cfg.method == "direct" or (cfg.method == "shaped" and not self._tensor_stage)
        if self._picked is None:  # given: each target from the best start it tried (so far)
            self.reference = [min(tried, key=lambda pair: pair[0])[1].copy() for tried in self._given_tried]
        elif on_w:
            self.reference = [pc.default.copy() if d else self._picked[j].copy() for j, d in zip(picks, self.from_default)]
        else:
            self.task_weights = self._picked[picks].copy()
            if self.from_default.any():  # guard: the targets the default won leave the stage, searched from it
                self._leave_tensor_stage([int(t) for t in np.flatnonzero(self.from_default)])
            if cfg.settle_stage:
                self._settled_leave()
        if not (self._picked is None and self._next_given_round()):
            self.phase = self._next_phase
            self._start_phase()
        return progress

    def _next_race_round(self) -> bool:
        """pick_race after its first round: the pick_race sources with the lowest fitness there (each was tried on
        one target) go on to the targets they were not tried on, cut to the budget left; False after round 2."""
        sources = len(self._picked)
        tried = np.isfinite(self._pick_fitness[:, :sources])
        if tried.sum() > sources:
            return False  # round 2 is done
        best = np.argsort(np.where(tried, self._pick_fitness[:, :sources], np.inf).min(axis=0), kind="stable")
        best = best[:self.config.pick_race]
        self._pick_columns = [[int(c) for c in best if not tried[t, c]] for t in range(len(self.targets))]
        left = self.config.budget - self.rollouts_used
        for columns in self._pick_columns:
            del columns[max(left, 0):]
            left -= len(columns)
        return any(self._pick_columns)

    def _next_given_round(self) -> bool:
        """s_init = given with several starts per target: the next round's choices, each failing target's next
        start (cut to the budget left); False when there is none (every target succeeds or has tried them all)."""
        self._given_round += 1
        j = self._given_round
        failing = [t for t, starts in enumerate(self._given_starts) if not self.best_success[t] and j < len(starts)]
        failing = failing[:self.config.budget - self.rollouts_used]
        self._choices = [[self._given_starts[t][j]] if t in failing else [] for t in range(len(self.targets))]
        self._pick_columns = [[0] if choices else [] for choices in self._choices]
        return bool(failing)

    def _leave_tensor_stage(self, tasks: list[int]) -> None:
        """shaped: ``tasks`` leave the Tensor stage's s and L phases, each with its own W search from its reference
        (at :meth:`_w_sigma`), shaped by the latent skills of the first to leave, beside the stage; when the pick
        leaves no task in the stage, there is none (the W phase follows the pick)."""
        if not self._own_es:
            self._own_shape = self._exploration_shape(self.latent)
        for t in tasks:
            if self._es_s is not None:
                del self._es_s[self._s_tasks.index(t)]
            self._s_tasks.remove(t)
            self._own_es[t] = self._new_w_search(self._w_sigma(t))
        if not self._s_tasks and self.phase == "pick":
            self._tensor_stage = False
            self.shape = self._own_shape
            self._next_phase = "w"

    def _settled_leave(self) -> None:
        """settle_stage: the Tensor stage's tasks whose incumbent succeeds leave it for a W search from it."""
        solved = [t for t in self._s_tasks if self.best_success[t]]
        for t in solved:
            self.reference[t] = self.best_weights[t].copy()
        if solved:
            self._leave_tensor_stage(solved)

    def _maybe_switch_phase(self) -> None:
        """Algorithm 1's alternation: the phase's block is handed over at its ES mean (PG-ELLA: a round ends)."""
        if self.phase == "w" and self.config.method == "pg_ella" and \
                self._phase_generations >= self.config.s_generations:
            self._ella_round()
            return
        if self.phase in ("w", "f"):
            return
        if self._tensor_stage and self.config.settle_stage:
            self._settled_leave()
        if self._tensor_stage and (self.rollouts_used >= self.config.tensor_share * self.config.budget
                                   or not self._s_tasks):
            # Tensor's stage is over: the full W from each task's incumbent, exploring the learned L's span
            self.shape = self._exploration_shape(self.latent)
            self.reference = [self.reference[t] if t in self._own_es else w.copy()  # a guarded target's search goes on
                              for t, w in enumerate(self.best_weights)]
            self._tensor_stage = False
            escape = self.config.escape
            self._escaping = escape == "unsolved" or (escape == "none_solved" and not self.best_success.any())
            if escape != "off":  # the escaping incumbents' searches leave the latent skills' shape
                self._isotropic = {t for t in range(len(self.targets)) if self._escapes(t) and t not in self._own_es}
            self.phase = "w"
            self._start_phase()
            return
        if self.phase == "s" and self._phase_generations >= self.config.s_generations:
            for t, es in zip(self._s_tasks, self.es):
                self.task_weights[t] = self.s_reference[t] + self.s_scale * np.asarray(es.mean)
            self.phase = "l"
            self._start_phase()
        elif self.phase == "l" and self._phase_generations >= self.config.l_generations:
            self.latent = self.l_reference + self.l_scale * np.asarray(self.es[0].mean).reshape(self.latent.shape)
            self.phase = "s"
            self._start_phase()

    # ------------------------------------------------------------------ results, checkpoints
    def result(self) -> LearnResult:
        return LearnResult(np.array(self.best_weights), self.best_cost.copy(), self.best_success.copy(),
                           self.total_cost, self.rollouts_used, list(self.history),
                           None if self.latent is None else self.latent.copy(), self.failed_rollouts,
                           self.best_in_cup.copy(), self.task_total_cost.copy(), self.task_rollouts.copy(),
                           self.from_default.copy())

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
        """Each incumbent whose episode stopped its ball at t_m is rolled out once more to the end, for
        ``best_in_cup`` (what the learner reports, never what it learns from: not charged to the budget, not in
        the costs; the episode is deterministic, so it is the incumbent's own episode, its ball simulated on)."""
        unknown = np.flatnonzero(~self.in_cup_known)
        if unknown.size:
            results = evaluator.evaluate([RolloutJob(self.targets[t], self.best_weights[t], self.config.policy)
                                          for t in unknown])
            for t, result in zip(unknown, results):
                self._note_in_cup(t, result)

    def save(self, path: str | Path) -> None:
        """Checkpoint the whole state (atomically: a kill mid-write leaves the previous checkpoint)."""
        atomic_write_bytes(path, pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL))

    @staticmethod
    def load(path: str | Path) -> TransferLearner:
        with open(path, "rb") as f:
            learner = pickle.load(f)
        if not isinstance(learner, TransferLearner):
            raise ValueError(f"{path} is not a TransferLearner checkpoint")
        learner.__dict__.setdefault("_offered", set())  # a checkpoint from before share_solved
        learner.__dict__.setdefault("_isotropic", set())  # ... before escape
        learner.__dict__.setdefault("_escaping", False)
        learner.__dict__.setdefault("best_task_cost", np.full(len(learner.targets), np.nan))  # ... escape_unrewarded
        learner.__dict__.setdefault("in_cup_known", np.ones(len(learner.targets), dtype=bool))  # ... stopped balls
        learner.__dict__.setdefault("_to_end", True)
        learner.__dict__.setdefault("_pick_fitness", None)  # ... pick_race
        learner.__dict__.setdefault("_pick_task_costs", None)
        if "_pick_columns" not in learner.__dict__ and learner.phase == "pick":
            learner._pick_columns = [list(range(len(choices))) for choices in learner._choices]
        if not hasattr(learner, "_own_es"):
            raise ValueError(f"{path} is a checkpoint of an older tbtl (before Shaped's guard); it cannot "
                             "resume here: remove it to start the run again")
        return learner
