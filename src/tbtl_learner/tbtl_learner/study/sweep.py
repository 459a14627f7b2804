"""The budget sweep: the paper's methods on four pairs at budgets below and above the study's.

Pairs (``SWEEP_PAIRS``): Reach -> BIC, Throw -> BIC, Throw -> Cast, Reach -> Throw, the transfers
across categories where the study's budget may favour one method. Each budget of
``Scale.sweep_budgets`` is a transfer study of its own on those pairs (same sources, targets and
seeds rules, exactly that many rollouts per run, its own journal so it resumes), written to
``<out>/sweep/budget_<b>/``; the study's own budget is read from ``<out>/transfer.json``.
"""

from __future__ import annotations

from pathlib import Path

from tbtl_learner.core.evaluation import Evaluator
from tbtl_learner.study.schema import PAPER_METHODS, Scale
from tbtl_learner.study.transfer import transfer_study

SWEEP_PAIRS = (("reach", "bic"), ("throw", "bic"), ("throw", "cast"), ("reach", "throw"))


def sweep_folder(out: Path, budget: int) -> Path:
    return Path(out) / "sweep" / f"budget_{budget}"


def budget_sweep(scale: Scale, evaluator: Evaluator, out: Path, methods=PAPER_METHODS, cache: str | Path = "out/sources",
                 log=print) -> list[dict]:
    """One transfer study per budget of ``scale.sweep_budgets`` on ``SWEEP_PAIRS`` with ``scale.sweep_seeds``."""
    studies = []
    for budget in scale.sweep_budgets:
        if log:
            log(f"budget sweep: {budget} rollouts per run")
        swept = Scale(**{**scale.__dict__, "budget": budget, "seeds": scale.sweep_seeds})
        studies.append(transfer_study(swept, evaluator, sweep_folder(out, budget), methods=tuple(methods), cache=cache,
                                      log=log, pairs=SWEEP_PAIRS))
    return studies
