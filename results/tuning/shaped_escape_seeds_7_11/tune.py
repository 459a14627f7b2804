"""Shaped (ours) as it was (SHAPED_OPTIONS before this record adopted escape, variant "hedge") and with
LearnConfig.escape "none_solved" at escape_sigma 3 ("escape_none3": in a run where no task succeeds at the switch
from the Tensor stage to the W search, the failing searches explore W isotropically), and Scratch, on all 16
pairs, seeds 7-11: targets 28-47, which the transfer study does not use (its seeds 2-6 take targets 8-27). The
contextual study uses these variants as its held-out set, but for its zero-shot regression and its fine-tuning,
neither of which runs this option.
Seeds 0-1 of the same variants are in ../shaped_escape_seeds_0_1.

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_escape_seeds_7_11/tune.py``; it keeps a journal
(runs.jsonl here) and resumes from it. Sources: the study's, cached in out/sources.
"""

from pathlib import Path

from tbtl_learner.core.learning import SHAPED_OPTIONS
from tbtl_learner.study.tuning import tune

# SHAPED_OPTIONS as this record ran them: before escape_unrewarded (../shaped_unrewarded_seeds_0_1_7_11)
SHAPED_OPTIONS = {**SHAPED_OPTIONS, "escape_unrewarded": 0.0}

HERE = Path(__file__).parent
SEEDS = (7, 8, 9, 10, 11)

if __name__ == "__main__":
    tune(HERE, {"hedge": ("shaped", {**SHAPED_OPTIONS, "escape": "off"}),  # SHAPED_OPTIONS as they were before
                "escape_none3": ("shaped", {**SHAPED_OPTIONS, "escape": "none_solved", "escape_sigma": 3.0}),
                "scratch": ("scratch", {})}, seeds=SEEDS)
