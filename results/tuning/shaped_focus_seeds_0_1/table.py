"""The tuning journal as a table: per pair, success at the end / mean cost per rollout over its 8 (seed, target)
units, for Shaped as it was (../shaped_guard_seeds_0_1, variant "guard"), each focus variant, and Scratch; then
per variant the pairs at >= 90% and the pairs cheaper than Scratch (lower total cost over the 8 units)."""

import json
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).parent
FAMILIES = ("reach", "throw", "bic", "cast")
NAMES = {"reach": "Reach", "throw": "Throw", "bic": "BIC", "cast": "Cast"}
VARIANTS = ("guard", "focus", "focus67", "focus83")

rows = [json.loads(line) for line in (HERE.parent / "shaped_guard_seeds_0_1" / "runs.jsonl").open()]
rows = [r for r in rows if r["variant"] in ("guard", "scratch")]
rows += [json.loads(line) for line in (HERE / "runs.jsonl").open()]
cells = defaultdict(list)
for r in rows:
    cells[(r["variant"], r["source"], r["target"])].append(r)
scratch = {(r["target"], r["seed"]): r["total_cost"] for r in rows if r["variant"] == "scratch"}


def text(runs):
    success = sum(r["success_rate"] for r in runs) / len(runs)
    cost = sum(r["total_cost"] for r in runs) / sum(r["rollouts"] for r in runs)
    return f"{success:.0%} / {cost:.1f}"


print("| pair | " + " | ".join(VARIANTS) + " | scratch |")
print("|---|" + "---|" * (len(VARIANTS) + 1))
for target in FAMILIES:
    for source in FAMILIES:
        print(f"| {NAMES[source]} -> {NAMES[target]} | "
              + " | ".join(text(cells[(v, source, target)]) for v in VARIANTS)
              + f" | {text(cells[('scratch', '-', target)])} |")
for v in VARIANTS:
    pairs = [cells[(v, s, t)] for t in FAMILIES for s in FAMILIES]
    at_90 = sum(sum(r["success_rate"] for r in runs) / len(runs) >= 0.9 - 1e-9 for runs in pairs)
    cheaper = sum(sum(r["total_cost"] for r in runs) < sum(scratch[(r["target"], r["seed"])] for r in runs)
                  for runs in pairs)
    print(f"\n{v}: {at_90} of 16 pairs at >= 90%, {cheaper} of 16 cheaper than Scratch", end="")
print()
