"""The tuning journal as a table: per variant and seed, each stage's success at its end, the BIC stage's mean
cost in its first generation (about 0: no rollout swung the ball above the rim, so the task term gave no
signal), its success at half its budget (Shaped's switch) and at its end, and the trials to BIC >= 90%."""

import json
from collections import defaultdict
from pathlib import Path


def first_cost(run):
    """The BIC stage's first generation's mean cost."""
    return next(p[2] for p in run["curve_cl"] if p[1] == "bic")


rows = [json.loads(line) for line in (Path(__file__).parent / "runs.jsonl").open()]
by_variant = defaultdict(list)


def at(run, family, trials=None):
    """The run's success on ``family``'s stage at its last point within ``trials`` (all: its end)."""
    points = [p for p in run["curve_cl"] if p[1] == family and (trials is None or p[0] <= trials)]
    return f"{points[-1][3]:.0%}" if points else "-"


for r in rows:
    by_variant[r["variant"]].append(r)
print("| variant | seed | reach end | throw end | BIC first generation: mean cost | BIC at 8000 | BIC end | "
      "first >= 90% |")
print("|---|---|---|---|---|---|---|---|")
for variant, runs in by_variant.items():
    for r in sorted(runs, key=lambda r: r["seed"]):
        print(f"| {variant} | {r['seed']} | {at(r, 'reach')} | {at(r, 'throw')} | {first_cost(r):.1f} | "
              f"{at(r, 'bic', 8000)} | {at(r, 'bic')} | {r['cl_first_90_at']} |")
    reached = sum(r["cl_first_90_at"] is not None for r in runs)
    print(f"| {variant} | all | | | | | | {reached} of {len(runs)} |")
