"""The tuning journals as a table over seeds 0, 1 and 7-11 (28 units per pair): Shaped as it is ("unrewarded50"),
with escape_keeps ("keeps"), and Scratch; then per variant the pairs at >= 90% and cheaper than Scratch. On the 4
pairs with a reach target both are escape_none3's runs (no catch term there: neither option acts, so they were not
run)."""

from pathlib import Path

from tbtl_learner.study.tuning import escape_baselines, journal, pair_table

HERE = Path(__file__).parent
TUNING = HERE.parent
none3, scratch = escape_baselines(TUNING)
variants = ("unrewarded50", "keeps")
reach = [{**r, "variant": v} for r in none3 if r["target"] == "reach" for v in variants]
rows = journal(TUNING / "shaped_unrewarded_seeds_0_1_7_11", ("unrewarded50",)) + journal(HERE, ("keeps",))
print(pair_table(rows + scratch + reach, variants))
