"""Shaped (ours) with LearnConfig.escape "unsolved" (at the switch from the Tensor stage to the W search, and at a
restart from an offer, a task whose incumbent fails searches W isotropically at escape_sigma, outside the
latent skills' shape), escape_sigma 3.0, on all 16 pairs, tuning seeds 0-1. Shaped as it is (SHAPED_OPTIONS,
with focus, share and hedged starts) is the journal of ../shaped_hedge_seeds_0_1 (variant "hedge"); a "check"
unit re-runs one of its units here.

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_escape_seeds_0_1/tune.py``; it keeps a journal
(runs.jsonl here) and resumes from it. Sources: the study's, cached in out/sources.
"""

from pathlib import Path

from tbtl_learner.core.learning import SHAPED_OPTIONS
from tbtl_learner.study.tuning import tune

# SHAPED_OPTIONS as this record ran them: before escape_unrewarded (../shaped_unrewarded_seeds_0_1_7_11)
SHAPED_OPTIONS = {**SHAPED_OPTIONS, "escape_unrewarded": 0.0}

HERE = Path(__file__).parent

if __name__ == "__main__":
    # SHAPED_OPTIONS as they were for this record (before escape was adopted from ../shaped_escape_seeds_7_11)
    tune(HERE, {"check": ("shaped", {**SHAPED_OPTIONS, "escape": "off"})}, seeds=(0,), pairs=[("cast", "throw")])
    tune(HERE, {"escape3": ("shaped", {**SHAPED_OPTIONS, "escape": "unsolved", "escape_sigma": 3.0})}, seeds=(0, 1))
    # Follow-up (after escape3's table): the failing searches escape only where no task succeeds at the switch.
    tune(HERE, {"escape_none3": ("shaped", {**SHAPED_OPTIONS, "escape": "none_solved", "escape_sigma": 3.0})},
         seeds=(0, 1))
