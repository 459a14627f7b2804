"""Shaped (ours) with LearnConfig.escape_unrewarded 0.1 and 0.5 ("unrewarded10", "unrewarded50": besides
escape "none_solved", in any run a failing catch task whose incumbent earns under that share of the catch reward b
at the switch from the Tensor stage explores W isotropically at escape_sigma), on the 12 pairs with a catch target
(a reach target has no catch term: its runs are the same to the bit), seeds 0, 1 and 7-11 (targets 0-7 and 28-47;
the transfer study's seeds 2-6 take targets 8-27). SHAPED_OPTIONS as they are ("escape_none3") and Scratch are the
journals of ../shaped_escape_seeds_0_1 and ../shaped_escape_seeds_7_11; the "check" unit re-runs one of them.

Run (after ``. scripts/setup.sh``): ``python results/tuning/shaped_unrewarded_seeds_0_1_7_11/tune.py``; it keeps a
journal (runs.jsonl here) and resumes from it. Sources: the study's, cached in out/sources.
"""

from pathlib import Path

from tbtl_learner.core.learning import SHAPED_OPTIONS
from tbtl_learner.study.tuning import CATCH_PAIRS, ESCAPE_SEEDS, tune

HERE = Path(__file__).parent

if __name__ == "__main__":
    # check: SHAPED_OPTIONS as they were before this record (escape_unrewarded 0)
    tune(HERE, {"check": ("shaped", {**SHAPED_OPTIONS, "escape_unrewarded": 0.0})}, seeds=(10,), pairs=(("cast", "throw"),))
    tune(HERE, {"unrewarded10": ("shaped", {**SHAPED_OPTIONS, "escape_unrewarded": 0.1}),
                "unrewarded50": ("shaped", {**SHAPED_OPTIONS, "escape_unrewarded": 0.5})},
         seeds=ESCAPE_SEEDS, pairs=CATCH_PAIRS)
