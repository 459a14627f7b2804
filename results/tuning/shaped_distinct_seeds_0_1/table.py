"""The tuning table of README.md: per pair, success at the end / mean cost per rollout over the 8 (seed, target)
units, for Shaped with distinct starts, Shaped as before (`guard` of ../shaped_guard_seeds_0_1) and Scratch;
then the decision rule's counts. Run: ``python results/tuning/shaped_distinct_seeds_0_1/table.py``."""

import json
from pathlib import Path

HERE = Path(__file__).parent
FAMILIES = ("reach", "throw", "bic", "cast")
NAMES = {"reach": "Reach", "throw": "Throw", "bic": "BIC", "cast": "Cast"}
rows = [json.loads(line) for line in (HERE / "runs.jsonl").open()]
rows += [r for r in map(json.loads, (HERE.parent / "shaped_guard_seeds_0_1" / "runs.jsonl").open())
         if r["variant"] in ("guard", "scratch")]
columns = ("distinct", "guard", "scratch")


def runs_of(variant: str, source: str, target: str) -> list[dict]:
    return [r for r in rows if r["variant"] == variant and r["target"] == target
            and (variant == "scratch" or r["source"] == source)]


def cell(variant: str, source: str, target: str) -> str:
    runs = runs_of(variant, source, target)
    if len(runs) < 2:
        return "-"
    success = sum(r["success_rate"] for r in runs) / len(runs)
    cost = sum(r["total_cost"] for r in runs) / sum(r["rollouts"] for r in runs)
    return f"{success:.0%} / {cost:.1f}"


def units(variant: str, source: str, target: str) -> int:
    return sum(sum(r["final_success"]) for r in runs_of(variant, source, target))


print("| pair | " + " | ".join(columns) + " |")
print("|---|" + "---|" * len(columns))
pairs = [(s, t) for t in FAMILIES for s in FAMILIES]
for source, target in pairs:
    print(f"| {NAMES[source]} -> {NAMES[target]} | " + " | ".join(cell(c, source, target) for c in columns) + " |")
done = [p for p in pairs if len(runs_of("distinct", *p)) == 2]
for variant in ("distinct", "guard"):
    at_90 = sum(units(variant, *p) >= 0.9 * 8 for p in done)
    print(f"\n{variant}: {at_90} of {len(done)} pairs at >= 90%; {sum(units(variant, *p) for p in done)} successful "
          f"units of {8 * len(done)}")
losses = [(p, units("guard", *p) - units("distinct", *p)) for p in done if units("guard", *p) - units("distinct", *p) > 0]
print(f"pairs where distinct starts lose units: {losses}")
