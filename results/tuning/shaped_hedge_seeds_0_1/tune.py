"""Shaped (ours) with LearnConfig.hedge_starts (every second target starts from a random source, Algorithm 1's
start, instead of its pick), on all 16 pairs, tuning seeds 0-1. Shaped as it is (SHAPED_OPTIONS, with focus and
share) is the journal of ../shaped_share_seeds_0_1 (variant "share").

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_hedge_seeds_0_1/tune.py``; it keeps a journal
(runs.jsonl here) and resumes from it. Sources: the study's, cached in out/sources.
"""

from pathlib import Path

from tbtl_learner.core.learning import SHAPED_OPTIONS
from tbtl_learner.study.tuning import tune

# SHAPED_OPTIONS as this record ran them: before escape_unrewarded (../shaped_unrewarded_seeds_0_1_7_11)
SHAPED_OPTIONS = {**SHAPED_OPTIONS, "escape_unrewarded": 0.0}

HERE = Path(__file__).parent

if __name__ == "__main__":
    tune(HERE, {"hedge": ("shaped", {**SHAPED_OPTIONS, "hedge_starts": True, "escape": "off"})}, seeds=(0, 1))
