"""The tuning journals as a table over seeds 0, 1 and 7-11 (28 units per pair): Shaped as it was ("current"),
with pick_race 4 and 8, and Scratch; per variant the pairs at >= 90% and cheaper than Scratch; then per variant
the pairs whose total cost is lower / higher than current's, the pick's rollouts, and whether the check unit
re-ran its journal row to the bit."""

from pathlib import Path

from tbtl_learner.study.tuning import ALL_PAIRS, escape_baselines, journal, pair_table

HERE = Path(__file__).parent
before, scratch = escape_baselines(HERE.parent)
current = [{**r, "variant": "current"} for r in before if r["target"] == "reach"] + [
    {**r, "variant": "current"} for r in journal(HERE.parent / "shaped_unrewarded_seeds_0_1_7_11", ("unrewarded50",))]
variants = tuple(v for v in ("race4", "race8") if journal(HERE, (v,)))
raced = journal(HERE, variants)
print(pair_table(current + scratch + raced, ("current", *variants)))
print()
total = {(r["variant"], r["source"], r["target"], r["seed"]): r["total_cost"] for r in current + raced}
for v in variants:
    lower = higher = 0
    for s, t in ALL_PAIRS:
        seeds = {r["seed"] for r in current if (r["source"], r["target"]) == (s, t)}
        mine, theirs = (sum(total[(name, s, t, seed)] for seed in seeds) for name in (v, "current"))
        lower, higher = lower + (mine < theirs), higher + (mine > theirs)
    print(f"{v}: total cost lower than current on {lower} of 16 pairs, higher on {higher}")
check = journal(HERE, ("check",))
same = [r for r in current if (r["source"], r["target"], r["seed"]) == ("cast", "throw", 10)]
print("check (cast -> throw, seed 10) the same as its journal row:",
      [r["total_cost"] for r in check] == [r["total_cost"] for r in same], [r["total_cost"] for r in check + same])
