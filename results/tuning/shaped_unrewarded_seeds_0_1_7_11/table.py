"""The tuning journals as a table over seeds 0, 1 and 7-11 (28 units per pair): Shaped as it is ("escape_none3"),
with escape_unrewarded 0.1 and 0.5, and Scratch; then per variant the pairs at >= 90% and cheaper than Scratch; then
whether the check unit re-ran its journal row to the bit. On the 4 pairs with a reach target the two variants are
escape_none3's runs (no catch term there: the option cannot act, so they were not run)."""

from pathlib import Path

from tbtl_learner.study.tuning import escape_baselines, journal, pair_table

HERE = Path(__file__).parent
before, scratch = escape_baselines(HERE.parent)
variants = ("unrewarded10", "unrewarded50")
reach = [{**r, "variant": v} for r in before if r["target"] == "reach" for v in variants]
print(pair_table(before + scratch + journal(HERE, variants) + reach, ("escape_none3", *variants)))
check = journal(HERE, ("check",))
same = [r for r in before if (r["source"], r["target"], r["seed"]) == ("cast", "throw", 10)]
print("check (cast -> throw, seed 10) the same as its journal row:",
      [r["total_cost"] for r in check] == [r["total_cost"] for r in same], [r["total_cost"] for r in check + same])
