"""The tuning journal as a table: per pair, success at the end / mean cost per rollout over its 8 (seed, target)
units, for Shaped as it was (../shaped_guard_seeds_0_1, variant "guard"), each focus variant, and Scratch; then
per variant the pairs at >= 90% and the pairs cheaper than Scratch (lower total cost over the 8 units)."""

from pathlib import Path

from tbtl_learner.study.tuning import journal, pair_table

HERE = Path(__file__).parent
rows = journal(HERE.parent / "shaped_guard_seeds_0_1", ("guard", "scratch")) + journal(HERE)
print(pair_table(rows, ("guard", "focus", "focus67", "focus83")))
