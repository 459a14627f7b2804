"""The tuning journal as a table: per pair, success at the end / mean cost per rollout over its 8 (seed, target)
units, for Shaped as it is (../shaped_share_seeds_0_1, variant "share"), with hedged starts ("hedge"), and
Scratch (../shaped_guard_seeds_0_1); then per variant the pairs at >= 90% and the pairs cheaper than Scratch."""

from pathlib import Path

from tbtl_learner.study.tuning import journal, pair_table

HERE = Path(__file__).parent
rows = (journal(HERE.parent / "shaped_guard_seeds_0_1", ("scratch",))
        + journal(HERE.parent / "shaped_share_seeds_0_1", ("share",)) + journal(HERE, ("hedge",)))
print(pair_table(rows, ("share", "hedge")))
