"""Contextual task weights: a family's learned policies as a function of its task parameters.

The paper's future work models "tasks within families as contextual policies rather than discrete
tasks". From the policies a family has learned (its sources: W_p for task parameters c_p) a
regression gives a zero-shot policy ``W(c)`` for a variant never learned, and learning can start
from it. Task parameters are normalised to [0, 1] by the family's ranges; W is regressed in search
units ((W - W_default) / row_scales, the learners' units). Three regressions are candidates:

* ``nearest``: the policy of the nearest learned task (a piecewise-constant regression);
* ``linear``: ridge regression of W on (1, c) (the ridge weight by leave-one-out error of W);
* ``kernel``: Gaussian-kernel ridge regression around the mean policy (length scale and ridge weight
  by leave-one-out error of W).

**The selection rule** uses the learned tasks only: each candidate predicts every learned task's
policy from the others (leave one out) and that prediction is rolled out on the task it was left out
of; the candidate with the highest success wins, ties going to the lower mean cost. So the rule
costs 3 P rollouts, which :func:`fit_contextual` reports. (Measured on the study's sources: policies
learned one task at a time are not smooth in c where their tasks have several solutions, and there
the nearest task beats any smooth fit.)

**Several policy sets for the same tasks** (:func:`fit_contextual_sets`): a family's sources exist as
imitation policies (fitted to computed demonstrations, which vary smoothly with c) and as the same
policies refined by RL, each on its own task (cheaper per task, but refinement moves neighbouring
tasks to different solutions). The rule then runs on every set and the best candidate of all wins,
by the same leave-one-out measure on the learned tasks (3 P rollouts per set).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tbtl_learner.core.evaluation import Evaluator, RolloutJob
from tbtl_learner.core.policy_classes import policy_class
from tbtl_sim.core.families import family
from tbtl_sim.core.tasks import TaskVariant

REGRESSIONS = ("nearest", "linear", "kernel")
RIDGE_WEIGHTS = (1e-3, 1e-2, 1e-1, 1.0)
LENGTH_SCALES = (0.2, 0.35, 0.5, 1.0)  # of the kernel, in units of each parameter's range


def normalised_parameters(family_name: str, variants: list[TaskVariant]) -> np.ndarray:
    """Task parameters c (V x n) in [0, 1] by the family's ranges."""
    ranges = np.array(family(family_name).parameter_ranges, dtype=float)
    values = np.array([v.parameters for v in variants], dtype=float)
    return (values - ranges[:, 0]) / (ranges[:, 1] - ranges[:, 0])


def _kernel(a: np.ndarray, b: np.ndarray, length_scale: float) -> np.ndarray:
    return np.exp(-((a[:, None, :] - b[None, :, :]) ** 2).sum(-1) / (2.0 * length_scale**2))


def _predict(regression: str, c: np.ndarray, y: np.ndarray, queries: np.ndarray, ridge: float,
             length_scale: float) -> np.ndarray:
    """Predictions at ``queries`` of the regression fitted to (c, y)."""
    if regression == "nearest":
        nearest = ((queries[:, None, :] - c[None, :, :]) ** 2).sum(-1).argmin(axis=1)
        return y[nearest]
    if regression == "linear":
        features = np.hstack([np.ones((len(c), 1)), c])
        coefficients = np.linalg.solve(features.T @ features + ridge * np.eye(features.shape[1]), features.T @ y)
        return np.hstack([np.ones((len(queries), 1)), queries]) @ coefficients
    if regression == "kernel":
        mean = y.mean(axis=0)
        alpha = np.linalg.solve(_kernel(c, c, length_scale) + ridge * np.eye(len(c)), y - mean)
        return mean + _kernel(queries, c, length_scale) @ alpha
    raise ValueError(f"unknown regression {regression!r}; expected one of {', '.join(REGRESSIONS)}")


def leave_one_out(regression: str, c: np.ndarray, y: np.ndarray, ridge: float = 0.0,
                  length_scale: float = 1.0) -> np.ndarray:
    """Each row of y predicted from the others (P x m)."""
    rows = np.arange(len(c))
    return np.array([_predict(regression, c[rows != p], y[rows != p], c[p:p + 1], ridge, length_scale)[0]
                     for p in rows])


def _hyperparameters(regression: str, c: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(ridge, length scale) of the lowest leave-one-out squared error of W."""
    if regression == "nearest":
        return 0.0, 0.0
    scales = LENGTH_SCALES if regression == "kernel" else (0.0,)
    grid = [(r, s) for r in RIDGE_WEIGHTS for s in scales]
    errors = [float(((leave_one_out(regression, c, y, r, s) - y) ** 2).sum()) for r, s in grid]
    return grid[int(np.argmin(errors))]


@dataclass
class ContextualWeights:
    """W(c) of one family: a regression of learned policies on their task parameters."""

    family: str
    regression: str
    parameters: np.ndarray  # P x n, normalised task parameters of the learned tasks
    search_weights: np.ndarray  # P x (D A), their policies in search units
    ridge: float = 0.0
    length_scale: float = 0.0
    policy: str = "rbf_pd"
    selection: dict = field(default_factory=dict)  # the selection rule's numbers per candidate
    # S x P x (D A): every policy set offered for the learned tasks (this one's first), the starts of starts_for
    neighbours: np.ndarray | None = None

    def weights_for(self, variants: list[TaskVariant]) -> np.ndarray:
        """Zero-shot policies W(c) (V x D x A) for variants of the family (repaired to stable gains)."""
        for v in variants:
            if v.family != self.family:
                raise ValueError(f"a {v.family} variant asked of the {self.family} contextual weights")
        pc = policy_class(self.policy)
        queries = normalised_parameters(self.family, variants)
        flat = _predict(self.regression, self.parameters, self.search_weights, queries, self.ridge, self.length_scale)
        return np.array([pc.repair(pc.default + pc.row_scales * z.reshape(pc.shape))[0] for z in flat])

    def starts_for(self, variants: list[TaskVariant], count: int) -> np.ndarray:
        """``count`` starts per variant (V x count x D x A) for fine-tuning: W(c) first, then the learned policies of
        the nearest learned tasks, nearest first, each task's policy sets in turn (this one's first; ``neighbours``),
        skipping a policy equal to an earlier start (W(c) is the nearest task's for the nearest regression, and a
        source that refinement did not improve is the same in both sets)."""
        if count < 1:
            raise ValueError(f"count must be >= 1 start per variant, got {count}")
        pc = policy_class(self.policy)
        sets = self.search_weights[None] if self.neighbours is None else self.neighbours
        zero_shot = self.weights_for(variants)
        distances = ((normalised_parameters(self.family, variants)[:, None, :] - self.parameters[None]) ** 2).sum(-1)
        starts = []
        for w, order in zip(zero_shot, distances.argsort(axis=1, kind="stable")):
            chosen = [w]
            for p in order:
                for z in sets[:, p]:
                    start = pc.repair(pc.default + pc.row_scales * z.reshape(pc.shape))[0]
                    if not any(np.array_equal(start, earlier) for earlier in chosen):
                        chosen.append(start)
                if len(chosen) >= count:
                    break
            if len(chosen) < count:
                raise ValueError(f"{count} starts asked, but the {sets.shape[0]} policy set(s) of {sets.shape[1]} "
                                 f"learned tasks give {len(chosen)}")
            starts.append(chosen[:count])
        return np.array(starts)


def fit_contextual(family_name: str, variants: list[TaskVariant], weights: np.ndarray, evaluator: Evaluator,
                   policy: str = "rbf_pd", regressions: tuple[str, ...] = REGRESSIONS) -> ContextualWeights:
    """The contextual weights of a family's learned policies ``weights`` (P x D x A) of ``variants``, the
    regression chosen by the selection rule (module docstring): 3 P rollouts on the learned tasks."""
    if len(variants) != len(weights) or len(variants) < 3:
        raise ValueError(f"need one policy per learned task and at least 3 tasks; got {len(weights)} policies "
                         f"for {len(variants)} tasks")
    pc = policy_class(policy)
    c = normalised_parameters(family_name, variants)
    y = np.array([((np.asarray(w) - pc.default) / pc.row_scales).ravel() for w in weights])
    fitted, jobs = {}, []
    for regression in regressions:
        ridge, length_scale = _hyperparameters(regression, c, y)
        fitted[regression] = (ridge, length_scale)
        for v, z in zip(variants, leave_one_out(regression, c, y, ridge, length_scale)):
            jobs.append(RolloutJob(v, pc.repair(pc.default + pc.row_scales * z.reshape(pc.shape))[0], policy))
    results = evaluator.evaluate(jobs)
    selection = {}
    for k, regression in enumerate(regressions):
        held = results[k * len(variants):(k + 1) * len(variants)]
        selection[regression] = {"loo_success": float(np.mean([r.success for r in held])),
                                 "loo_mean_cost": float(np.mean([r.cost for r in held])),
                                 "ridge": fitted[regression][0], "length_scale": fitted[regression][1]}
    best = min(regressions, key=lambda r: (-selection[r]["loo_success"], selection[r]["loo_mean_cost"]))
    return ContextualWeights(family_name, best, c, y, *fitted[best], policy,
                             {"candidates": selection, "rollouts": len(jobs)})


def fit_contextual_sets(family_name: str, variants: list[TaskVariant], policy_sets: dict[str, np.ndarray],
                        evaluator: Evaluator, policy: str = "rbf_pd",
                        regressions: tuple[str, ...] = REGRESSIONS) -> ContextualWeights:
    """The contextual weights of the best of several sets of policies for the same learned tasks (module
    docstring): each set fitted by :func:`fit_contextual`; the winner's ``selection`` holds every set's
    candidates (``sets``), which set won (``policy_set``) and the rollouts of all."""
    if not policy_sets:
        raise ValueError("at least one set of policies is needed")
    fits = {name: fit_contextual(family_name, variants, weights, evaluator, policy, regressions)
            for name, weights in policy_sets.items()}

    def score(name: str) -> tuple[float, float]:
        chosen = fits[name].selection["candidates"][fits[name].regression]
        return -chosen["loo_success"], chosen["loo_mean_cost"]

    best = min(fits, key=score)
    winner = fits[best]
    winner.neighbours = np.stack([fits[best].search_weights] + [fit.search_weights for name, fit in fits.items()
                                                                 if name != best])
    winner.selection = {**winner.selection, "policy_set": best,
                        "sets": {name: fit.selection["candidates"] for name, fit in fits.items()},
                        "rollouts": sum(fit.selection["rollouts"] for fit in fits.values())}
    return winner
