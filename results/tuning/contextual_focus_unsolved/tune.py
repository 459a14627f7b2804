"""Fine-tuning from the contextual weights with and without ``focus_unsolved`` (the W searches of tasks whose
incumbent already succeeds pause until every task does), on the tuning variants 0-27 of BIC and casting
(``tbtl_learner.study.tuning.contextual_fine_tuning``). The option is off by default, so a rebuild of the sources
for today's fingerprint gives the same policies.

Run (after ``. scripts/setup.sh``): ``python results/tuning/contextual_focus_unsolved/tune.py``; writes runs.json.
"""

from pathlib import Path

from tbtl_learner.study.tuning import contextual_fine_tuning

HERE = Path(__file__).parent

if __name__ == "__main__":
    contextual_fine_tuning(HERE, "focus_unsolved")
