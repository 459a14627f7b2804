"""The tuning table of README.md: per pair, success at the end / mean cost per rollout over the 8 (seed, target)
units, for the guard variants, Shaped without the guard (tensor50_sigma05 of ../shaped_latent_seeds_0_1, the same
options) and Scratch. Run: ``python results/tuning/shaped_guard_seeds_0_1/table.py``."""

import json
from pathlib import Path

HERE = Path(__file__).parent
FAMILIES = ("reach", "throw", "bic", "cast")
NAMES = {"reach": "Reach", "throw": "Throw", "bic": "BIC", "cast": "Cast"}
rows = [json.loads(line) for line in (HERE / "runs.jsonl").open()]
rows += [r for r in map(json.loads, (HERE.parent / "shaped_latent_seeds_0_1" / "runs.jsonl").open())
         if r["variant"] == "tensor50_sigma05"]
columns = ("guard", "guard_fitness", "tensor50_sigma05", "scratch")


def cell(variant: str, source: str, target: str) -> str:
    runs = [r for r in rows if r["variant"] == variant and r["target"] == target
            and (variant == "scratch" or r["source"] == source)]
    if len(runs) < 2:
        return "-"
    success = sum(r["success_rate"] for r in runs) / len(runs)
    cost = sum(r["total_cost"] for r in runs) / sum(r["rollouts"] for r in runs)
    guarded = sum(sum(r.get("from_default") or []) for r in runs)
    return f"{success:.0%} / {cost:.1f}" + (f" ({guarded} from default)" if guarded else "")


print("| pair | " + " | ".join(columns) + " |")
print("|---|" + "---|" * len(columns))
for target in FAMILIES:
    for source in FAMILIES:
        print(f"| {NAMES[source]} -> {NAMES[target]} | " + " | ".join(cell(c, source, target) for c in columns) + " |")
