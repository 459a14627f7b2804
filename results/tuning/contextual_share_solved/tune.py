"""Fine-tuning from the contextual weights with and without ``share_solved`` (a solved task's incumbent is rolled
out once on each unsolved task of its group; a task it beats restarts its W search from it), on the tuning
variants 0-27 of BIC and casting (``tbtl_learner.study.tuning.contextual_fine_tuning``).

Run (after ``. scripts/setup.sh``): ``python results/tuning/contextual_share_solved/tune.py``; writes runs.json.
"""

from pathlib import Path

from tbtl_learner.study.tuning import contextual_fine_tuning

HERE = Path(__file__).parent

if __name__ == "__main__":
    contextual_fine_tuning(HERE, "share_solved")
