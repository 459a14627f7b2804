"""The tuning journal as a table: per pair, success at the end / mean cost per rollout over its 8 (seed, target)
units, for Shaped as it is (../shaped_focus_seeds_0_1, variant "focus"), with share_solved ("share"), with every
unsolved target restarting from its best offer ("share_best_offer"), and Scratch (../shaped_guard_seeds_0_1);
then per variant the pairs at >= 90% and the pairs cheaper than Scratch."""

from pathlib import Path

from tbtl_learner.study.tuning import journal, pair_table

HERE = Path(__file__).parent
VARIANTS = ("focus", "share", "share_best_offer")
rows = (journal(HERE.parent / "shaped_guard_seeds_0_1", ("scratch",))
        + journal(HERE.parent / "shaped_focus_seeds_0_1", ("focus",)) + journal(HERE, VARIANTS))
print(pair_table(rows, VARIANTS))
