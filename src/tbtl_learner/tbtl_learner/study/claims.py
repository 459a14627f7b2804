"""The transfer study's claims as data: each paper claim or goal with what was measured, the test behind it and its
verdict (computed here; :mod:`tbtl_learner.study.report` only renders them, and writes them to ``claims.json``).

Units are (seed, target) outcomes of a pair (``statistics.pair_units``); an ordering of two methods on a pair is a
two-sided Wilcoxon signed-rank test on mean cost per rollout over the paired units, counted where the first is
significantly lower (p < 0.05), and in brackets where that survives Holm's correction over the pairs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from tbtl_learner.study.schema import LABELS, NAMES, PAPER_METHODS
from tbtl_learner.study.statistics import holm, lower_significantly, pair_units, paired_test

COST = "cost_per_rollout"
SUCCESS_LEVEL = 0.9  # a pair "reaches" success when its mean over units is at least this
GOAL_PAIRS = 12  # of 16: the orderings' and ours' cost goal


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str  # as the report states it
    value: int | float | None  # the measured count (or share)
    of: int | None  # out of (pairs)
    corrected: int | None  # the count under Holm's correction, where a test is behind it
    test: str  # what the value rests on
    verdict: str  # holds | does not hold | better on more pairs | worse on more pairs | tied | -
    detail: str = ""  # the measured values in words (the pairs it holds on, per-family rates)
    pairs: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def verdict(holds: bool) -> str:
    return "holds" if holds else "does not hold"


class TransferEvidence:
    """The units of every (pair, method) of a study and their paired tests, computed once."""

    def __init__(self, transfer: dict, methods: list[str]) -> None:
        self.families = transfer["families"]
        self.pairs = [(s, t) for s in self.families for t in self.families]
        self.methods = methods
        self.units = {(s, t, m): pair_units(transfer, s, t, m) for s, t in self.pairs for m in methods}
        self._tests: dict[tuple, dict] = {}

    def test(self, s: str, t: str, a: str, b: str) -> dict:
        """The paired test of a's cost minus b's on pair (s, t)."""
        key = (s, t, a, b)
        if key not in self._tests:
            self._tests[key] = paired_test(self.units[(s, t, a)], self.units[(s, t, b)], COST)
        return self._tests[key]

    def significant(self, a: str, b: str, corrected: bool = False) -> list[bool]:
        """Per pair: a's cost is significantly lower than b's (with Holm's correction over the pairs)."""
        tests = [self.test(s, t, a, b) for s, t in self.pairs]
        lower = [lower_significantly(x) for x in tests]
        if not corrected:
            return lower
        keep = holm([x["p"] if np.isfinite(x["p"]) else 1.0 for x in tests])
        return [lo and k for lo, k in zip(lower, keep)]

    def success(self, s: str, t: str, m: str) -> float:
        return float(np.mean([u["success"] for u in self.units[(s, t, m)].values()] or [0.0]))

    def pairs_reaching(self, m: str, level: float = SUCCESS_LEVEL) -> int:
        return sum(self.success(s, t, m) >= level for s, t in self.pairs)

    def names(self, flags: list[bool]) -> list[str]:
        return [f"{NAMES[s]} -> {NAMES[t]}" for (s, t), f in zip(self.pairs, flags) if f]


def comparisons(table: list[str], ours: list[str]) -> list[tuple[str, str]]:
    """The orderings the report tests, among the methods present."""
    wanted = (("tensor", "matrix"), ("tensor", "direct"), ("tensor", "scratch"), ("matrix", "direct"),
              ("direct", "scratch"), *[(o, m) for o in ours for m in ("tensor", "direct")],
              ("shaped", "matrix"), ("shaped", "scratch"), ("shaped", "tensor_best"))
    return [(a, b) for a, b in wanted if a in table and b in table]


def paper_claims(e: TransferEvidence) -> list[Claim]:
    n, claims = len(e.pairs), []
    if "tensor" in e.methods:
        k = e.pairs_reaching("tensor")
        claims.append(Claim("Tensor reaches >= 90% success on every pair", k, n, None,
                            "mean success over units per pair", verdict(k == n)))
    if all(m in e.methods for m in PAPER_METHODS):
        steps = (("tensor", "matrix"), ("matrix", "direct"), ("direct", "scratch"))
        chain = [all(x) for x in zip(*[e.significant(a, b) for a, b in steps])]
        chain_holm = [all(x) for x in zip(*[e.significant(a, b, True) for a, b in steps])]
        claims.append(Claim(f"cost Tensor < Matrix < Direct < Scratch, each step p < 0.05, on >= {GOAL_PAIRS} pairs",
                            sum(chain), n, sum(chain_holm), "Wilcoxon signed-rank per step, per pair",
                            verdict(sum(chain) >= GOAL_PAIRS), pairs=e.names(chain)))
    return claims


def scratch_claims(e: TransferEvidence) -> list[Claim]:
    if "scratch" not in e.methods:
        return []
    rates = {t: e.success(e.families[0], t, "scratch") for t in e.families}
    holds = all(rates.get(f, np.nan) >= 0.5 for f in ("reach", "throw")) and \
        all(rates.get(f, np.nan) < 0.5 for f in ("bic", "cast"))
    return [Claim("Scratch succeeds on reach and throw, mostly fails BIC and casting", None, None, None,
                  "mean success over units per target family", verdict(holds),
                  ", ".join(f"{NAMES[t]} {v:.0%}" for t, v in rates.items()))]


def ordering_claims(e: TransferEvidence, ours: list[str]) -> list[Claim]:
    claims = []
    for a, b in comparisons(e.methods, ours):
        better, worse = sum(e.significant(a, b)), sum(e.significant(b, a))
        word = "better on more pairs" if better > worse else ("worse on more pairs" if worse > better else "tied")
        claims.append(Claim(f"{LABELS[a]} cost significantly lower than {LABELS[b]}", better, len(e.pairs),
                            sum(e.significant(a, b, True)), "Wilcoxon signed-rank per pair", word,
                            f"the reverse: {worse}"))
    return claims


def ours_claims(e: TransferEvidence, ours: list[str]) -> list[Claim]:
    n = len(e.pairs)
    claims = [Claim(f"(ours) {LABELS[m]} reaches >= 90% success", e.pairs_reaching(m), n, None,
                    "mean success over units per pair", "-") for m in ours]
    baselines = [b for b in PAPER_METHODS if b in e.methods]
    if "shaped" in e.methods and baselines:
        wins = [all(x) for x in zip(*[e.significant("shaped", b) for b in baselines])]
        wins_holm = [all(x) for x in zip(*[e.significant("shaped", b, True) for b in baselines])]
        k = e.pairs_reaching("shaped")
        claims += [Claim(f"(ours) {LABELS['shaped']} >= 90% success on all {n} pairs", k, n, None,
                         "mean success over units per pair", verdict(k == n)),
                   Claim(f"(ours) {LABELS['shaped']} cost significantly lower than each of "
                         f"{', '.join(LABELS[b] for b in baselines)} on >= {GOAL_PAIRS} pairs", sum(wins), n,
                         sum(wins_holm), "Wilcoxon signed-rank per pair, against each", verdict(sum(wins) >= GOAL_PAIRS),
                         pairs=e.names(wins))]
    return claims


def transfer_claims(e: TransferEvidence, ours: list[str]) -> list[Claim]:
    """Every claim of the transfer section, in the order the report lists them."""
    return paper_claims(e) + ordering_claims(e, ours) + scratch_claims(e) + ours_claims(e, ours)


def measured_text(c: Claim) -> str:
    """The measured column: the count of pairs (Holm-corrected in brackets), the pairs, what else was measured."""
    parts = []
    if c.value is not None:
        parts.append(f"{c.value} of {c.of}" if c.corrected is None else f"{c.value} [{c.corrected}]")
    if c.pairs:
        parts[-1:] = [f"{parts[-1]}: {', '.join(c.pairs)}" if parts else ", ".join(c.pairs)]
    if c.detail:
        parts.append(c.detail)
    return "; ".join(parts) or "-"
