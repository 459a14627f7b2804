"""Fine-tuning from the contextual weights with 1, 2, 4 or 8 starts per task (W(c), then the policies of the nearest
learned tasks, each task's policy sets in turn: ``ContextualWeights.starts_for``; a failing task tries its next start,
one rollout per round, before its W search), on the tuning variants 0-27 of BIC and casting
(``tbtl_learner.study.tuning.contextual_fine_tuning``).

Run (after ``. scripts/setup.sh``): ``python results/tuning/contextual_starts/tune.py``; writes runs.json.
"""

from pathlib import Path

from tbtl_learner.study.tuning import contextual_fine_tuning

HERE = Path(__file__).parent

if __name__ == "__main__":
    contextual_fine_tuning(HERE, starts=(1, 2, 4, 8))
