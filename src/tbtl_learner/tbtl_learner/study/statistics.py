"""The study's statistics: per-(seed, target) outcomes, bootstrap intervals and paired tests.

The unit of every statistic is one target variant learned in one seed's run (a study with 5 seeds
of 4 targets has 20 units per method and pair; seeds learn disjoint targets). Per unit:

* ``success``: the target's best policy succeeds (the paper's criterion at t_m);
* ``in_cup``: that policy's ball is inside the cup/basket when the episode ends (catch families);
* ``cost_per_rollout``: the J summed over the target's rollouts, divided by their count (every run
  spends its budget exactly, and the targets of a run share it about equally, so this orders the
  methods as the total cost does);
* ``auc``: the area under the target's success curve (the incumbent succeeds) over the budget, 0..1.

Intervals: 95% bootstrap (scipy.stats.bootstrap, percentile, 10,000 resamples, fixed seed) of the
mean over units. Tests: two-sided Wilcoxon signed-rank (scipy.stats.wilcoxon) on the paired units of
two methods on one pair (same seed, same target); Holm's correction over a family of tests.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from tbtl_learner.study.schema import pair_rows

METRICS = ("success", "in_cup", "cost_per_rollout", "auc")
RESAMPLES = 10_000
LEVEL = 0.95
ALPHA = 0.05


def success_auc(task_success_curve: list, target: int, budget: int) -> float:
    """Area under one target's success curve (a step function of the rollouts spent), over the budget."""
    area, last_rollouts, last_value = 0.0, 0, 0.0
    for rollouts, successes in task_success_curve:
        area += last_value * (rollouts - last_rollouts)
        last_rollouts, last_value = rollouts, float(successes[target])
    area += last_value * max(budget - last_rollouts, 0)
    return area / budget


def unit_outcomes(row: dict, budget: int) -> list[dict]:
    """The per-target outcomes of one run (module docstring), keyed by (seed, target index)."""
    units = []
    for t in range(row["targets"]):
        rollouts = row["task_rollouts"][t]
        units.append({
            "key": (row["seed"], t),
            "success": float(row["final_success"][t]),
            "in_cup": float(row["final_in_cup"][t]),
            "cost_per_rollout": row["task_total_cost"][t] / rollouts if rollouts else float("nan"),
            "auc": success_auc(row["task_success_curve"], t, budget),
        })
    return units


def pair_units(study: dict, source: str, target: str, label: str) -> dict[tuple, dict]:
    """Every unit of one method on one pair, keyed by (seed, target index)."""
    budget = study["scale"]["budget"]
    return {u["key"]: u for r in pair_rows(study, source, target, label) for u in unit_outcomes(r, budget)}


def bootstrap_interval(values, seed: int = 0) -> tuple[float, float, float]:
    """Mean and its 95% percentile-bootstrap interval; a constant sample's interval is that constant."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(x.mean())
    if x.size < 2 or np.all(x == x[0]):
        return mean, mean, mean
    result = stats.bootstrap((x,), np.mean, n_resamples=RESAMPLES, confidence_level=LEVEL, method="percentile",
                             random_state=np.random.default_rng(seed))
    return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)


def paired_test(a: dict[tuple, dict], b: dict[tuple, dict], metric: str) -> dict:
    """Wilcoxon signed-rank of ``a - b`` on their common units: the mean difference, the p-value, n.
    All differences zero: p = 1 (nothing tells them apart)."""
    keys = sorted(set(a) & set(b))
    d = np.array([a[k][metric] - b[k][metric] for k in keys], dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return {"n": 0, "mean_difference": float("nan"), "p": float("nan")}
    if np.all(d == 0):
        return {"n": int(d.size), "mean_difference": 0.0, "p": 1.0}
    p = float(stats.wilcoxon(d, zero_method="zsplit", alternative="two-sided").pvalue)
    return {"n": int(d.size), "mean_difference": float(d.mean()), "p": p}


def lower_significantly(test: dict, alpha: float = ALPHA) -> bool:
    """``a`` has the lower value (a cost) and the difference is significant."""
    return bool(np.isfinite(test["p"]) and test["p"] < alpha and test["mean_difference"] < 0)


def holm(p_values: list[float], alpha: float = ALPHA) -> list[bool]:
    """Holm-Bonferroni: which of a family of tests reject at family-wise level ``alpha``."""
    order = np.argsort(p_values)
    reject = [False] * len(p_values)
    for rank, i in enumerate(order):
        if not p_values[i] < alpha / (len(p_values) - rank):
            break
        reject[i] = True
    return reject
