"""The journal as issue 14's two goals over seeds 0, 1 and 7-11 (28 (seed, target) units per pair): per variant of
Shaped, the pairs at >= 90% success, and the pairs on which its cost per rollout is significantly lower (paired
Wilcoxon signed-rank, p < 0.05, as the study's report tests) than each of Scratch, Direct, Matrix and Tensor; then
per pair and variant which of the four it beats, and each variant against current run by run.

``python results/tuning/shaped_cost_goal_seeds_0_1_7_11/table.py [variant ...]`` (default: every variant run)."""

import sys
from pathlib import Path

import numpy as np
from scipy import stats

from tbtl_learner.study.statistics import lower_significantly, paired_test
from tbtl_learner.study.tuning import ALL_PAIRS, journal

HERE = Path(__file__).parent
PAPER = ("scratch", "direct", "matrix", "tensor")
NAMES = {"reach": "Reach", "throw": "Throw", "bic": "BIC", "cast": "Cast"}
rows = journal(HERE)
shaped = [v for v in dict.fromkeys(r["variant"] for r in rows) if v not in PAPER and not v.startswith("check")]
variants = sys.argv[1:] or shaped


def units(variant: str, source: str, target: str) -> dict:
    """(seed, target index) -> that unit's cost per rollout and success, of one variant on one pair."""
    source = "-" if variant == "scratch" else source
    return {(r["seed"], i): {"cost_per_rollout": c / n, "success": float(s)}
            for r in rows if (r["variant"], r["source"], r["target"]) == (variant, source, target)
            for i, (c, n, s) in enumerate(zip(r["task_total_cost"], r["task_rollouts"], r["final_success"]))}


print("| pair | " + " | ".join(f"{v}: success / cost per rollout / beats" for v in variants) + " |")
print("|---|" + "---|" * len(variants))
goal = {v: [] for v in variants}
at_90 = {v: 0 for v in variants}
beats = {(v, m): 0 for v in variants for m in PAPER}
for source, target in ALL_PAIRS:
    cells = []
    for v in variants:
        mine = units(v, source, target)
        if len(mine) != 28:
            cells.append(f"({len(mine)} units)")
            continue
        won = [m for m in PAPER if lower_significantly(paired_test(mine, units(m, source, target), "cost_per_rollout"))]
        for m in won:
            beats[(v, m)] += 1
        success = np.mean([u["success"] for u in mine.values()])
        at_90[v] += success >= 0.9 - 1e-9
        if len(won) == len(PAPER):
            goal[v].append(f"{NAMES[source]} -> {NAMES[target]}")
        cost = np.mean([u["cost_per_rollout"] for u in mine.values()])
        cells.append(f"{success:.0%} / {cost:.1f} / {', '.join(m[0].upper() for m in won) or '-'}")
    print(f"| {NAMES[source]} -> {NAMES[target]} | " + " | ".join(cells) + " |")
print("\nbeats: S Scratch, D Direct, M Matrix, T Tensor (significantly lower cost per rollout, p < 0.05)\n")
for v in variants:
    print(f"{v}: {at_90[v]} of 16 pairs at >= 90%; the cost goal on {len(goal[v])} of 16 ({', '.join(goal[v])}); "
          + ", ".join(f"cheaper than {m} on {beats[(v, m)]}" for m in PAPER))
runs = {(r["variant"], r["source"], r["target"], r["seed"]): r for r in rows}
for v in variants:
    if v == "current":
        continue
    pairs = [(runs[k], runs[("current", *k[1:])]) for k in runs if k[0] == v and ("current", *k[1:]) in runs]
    if not pairs:
        continue
    d = np.array([(a["total_cost"] - b["total_cost"]) / a["rollouts"] for a, b in pairs])
    gained = sum(sum(a["final_success"]) > sum(b["final_success"]) for a, b in pairs)
    lost = sum(sum(a["final_success"]) < sum(b["final_success"]) for a, b in pairs)
    p = stats.wilcoxon(d[d != 0]).pvalue if np.any(d != 0) else 1.0
    print(f"{v} against current over {len(pairs)} runs: cost per rollout {d.mean():+.2f} on average, lower in "
          f"{(d < 0).sum()}, higher in {(d > 0).sum()} (Wilcoxon p = {p:.2g}); runs that gained a target {gained}, "
          f"lost one {lost}")
for check in (r for r in rows if r["variant"].startswith("check")):
    same = [r["total_cost"] for r in rows if r["variant"] == "current" and
            (r["source"], r["target"], r["seed"]) == (check["source"], check["target"], check["seed"])]
    print(f"{check['variant']} ({check['source']} -> {check['target']}, seed {check['seed']}, SHAPED_OPTIONS with the variants' "
          f"code) the same as current's row: {same == [check['total_cost']]}")
