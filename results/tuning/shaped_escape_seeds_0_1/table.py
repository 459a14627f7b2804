"""The tuning journal as a table: per pair, success at the end / mean cost per rollout over its 8 (seed, target)
units, for Shaped as it is (../shaped_hedge_seeds_0_1, variant "hedge"), with escape_unsolved at escape_sigma 3
("escape3"), and Scratch (../shaped_guard_seeds_0_1); then per variant the pairs at >= 90% and the pairs cheaper
than Scratch."""

from pathlib import Path

from tbtl_learner.study.tuning import journal, pair_table

HERE = Path(__file__).parent
rows = (journal(HERE.parent / "shaped_guard_seeds_0_1", ("scratch",))
        + journal(HERE.parent / "shaped_hedge_seeds_0_1", ("hedge",)) + journal(HERE, ("escape3", "escape_none3")))
print(pair_table(rows, ("hedge", "escape3", "escape_none3")))
