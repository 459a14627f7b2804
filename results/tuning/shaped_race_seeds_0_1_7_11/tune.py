"""Shaped (ours) with LearnConfig.pick_race 4 ("race4": the pick tries each source on one target, round robin, and
the default on every target, then the 4 best sources of that round on the other targets),
on all 16 pairs, seeds 0, 1 and 7-11 (targets 0-7 and 28-47; the transfer study's seeds 2-6 take targets 8-27).
SHAPED_OPTIONS as they are ("current") and Scratch are the journals of ../shaped_unrewarded_seeds_0_1_7_11
(unrewarded50, the 12 catch pairs), ../shaped_escape_seeds_0_1 and ../shaped_escape_seeds_7_11 (escape_none3 on the
4 reach pairs, where escape_unrewarded cannot act; Scratch); the "check" unit re-runs one of them with this code.

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_race_seeds_0_1_7_11/tune.py``; it keeps a
journal (runs.jsonl here) and resumes from it. Sources: the study's, cached in out/sources.
"""

from pathlib import Path

from tbtl_learner.core.learning import SHAPED_OPTIONS
from tbtl_learner.study.tuning import ESCAPE_SEEDS, tune

HERE = Path(__file__).parent
BEFORE = {**SHAPED_OPTIONS, "pick_race": 0}  # SHAPED_OPTIONS before this record

if __name__ == "__main__":
    tune(HERE, {"check": ("shaped", BEFORE)}, seeds=(10,), pairs=(("cast", "throw"),))
    tune(HERE, {"race4": ("shaped", {**BEFORE, "pick_race": 4})}, seeds=ESCAPE_SEEDS)
    # added after race4's result, its rule fixed before its runs (README): a wider second round
    tune(HERE, {"race8": ("shaped", {**BEFORE, "pick_race": 8})}, seeds=ESCAPE_SEEDS)
