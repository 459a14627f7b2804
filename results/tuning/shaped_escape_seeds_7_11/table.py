"""The tuning journals as a table over seeds 0, 1 and 7-11 (28 units per pair): Shaped as it is ("hedge"), with
escape "none_solved" ("escape_none3"), and Scratch; then per variant the pairs at >= 90% and cheaper than Scratch."""

from pathlib import Path

from tbtl_learner.study.tuning import journal, pair_table

HERE = Path(__file__).parent
rows = (journal(HERE.parent / "shaped_guard_seeds_0_1", ("scratch",))
        + journal(HERE.parent / "shaped_hedge_seeds_0_1", ("hedge",))
        + journal(HERE.parent / "shaped_escape_seeds_0_1", ("escape_none3",)) + journal(HERE))
print(pair_table(rows, ("hedge", "escape_none3")))
