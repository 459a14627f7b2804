"""The transfer study's claims as data: verdicts on study results whose verdict is known by construction."""

import numpy as np

from tbtl_learner.study.claims import TransferEvidence, measured_text, transfer_claims
from tbtl_sim.core.families import FAMILIES

BUDGET, TARGETS, SEEDS = 100, 2, range(10)


def study(cost: dict, success: dict) -> dict:
    """Runs of every method on every pair whose units have cost ``cost[method](s, t, seed, k)`` per rollout and
    success ``success[method](s, t)``; Scratch once per target (its source '-')."""
    runs = []
    for method in cost:
        for s in (["-"] if method == "scratch" else FAMILIES):
            for t in FAMILIES:
                for seed in SEEDS:
                    done = [bool(success[method](s, t)) for _ in range(TARGETS)]
                    runs.append({"source": s, "target": t, "method": method, "seed": seed, "targets": TARGETS,
                                 "final_success": done, "final_in_cup": done,
                                 "task_total_cost": [cost[method](s, t, seed, k) * 50 for k in range(TARGETS)],
                                 "task_rollouts": [50] * TARGETS, "task_success_curve": [(BUDGET, done)]})
    return {"families": list(FAMILIES), "scale": {"budget": BUDGET}, "runs": runs}


def noise(seed: int, k: int) -> float:
    return float(np.sin(7.0 * seed + 3.0 * k))  # distinct per unit, so the signed ranks are not all tied


class Claims:
    def __init__(self, transfer: dict) -> None:
        self.claims = transfer_claims(TransferEvidence(transfer, ["scratch", "direct", "matrix", "tensor", "shaped"]),
                                      ["shaped"])

    def __getitem__(self, start: str):
        exact = [c for c in self.claims if c.claim == start]
        (claim,) = exact or [c for c in self.claims if c.claim.startswith(start)]
        return claim


def claims_of(transfer: dict) -> Claims:
    return Claims(transfer)


def test_an_ordering_that_holds_on_every_pair_holds_and_one_that_is_reversed_is_worse_on_more():
    """Tensor < Matrix < Direct < Scratch by 10 per rollout on every unit: the chain holds on 16 of 16 pairs, also
    under Holm (20 units, all differences one sign: p ~ 2e-6 < 0.05 / 16); Shaped costs more than Tensor everywhere:
    'Shaped lower than Tensor' is worse on more pairs and its cost goal does not hold; Tensor fails on one pair."""
    level = {"tensor": 0.0, "matrix": 10.0, "direct": 20.0, "scratch": 30.0, "shaped": 5.0}
    cost = {m: (lambda s, t, seed, k, m=m: level[m] + noise(seed, k)) for m in level}
    success = {m: (lambda s, t: True) for m in level}
    success["tensor"] = lambda s, t: (s, t) != ("bic", "cast")
    success["scratch"] = lambda s, t: t in ("reach", "throw")
    claims = claims_of(study(cost, success))
    chain = claims["cost Tensor < Matrix < Direct < Scratch, each step p < 0.05,"]
    assert (chain.value, chain.corrected, chain.of, chain.verdict) == (16, 16, 16, "holds")
    tensor = claims["Tensor reaches"]
    assert (tensor.value, tensor.verdict) == (15, "does not hold")
    reverse = claims["Shaped (ours) cost significantly lower than Tensor"]
    assert (reverse.value, reverse.verdict, reverse.detail) == (0, "worse on more pairs", "the reverse: 16")
    goal = claims["(ours) Shaped (ours) cost significantly lower than each"]
    assert (goal.value, goal.verdict) == (0, "does not hold")
    assert claims["Scratch succeeds on reach and throw, mostly fails BIC and casting"].verdict == "holds"
    assert claims["(ours) Shaped (ours) >= 90% success on all 16 pairs"].verdict == "holds"


def test_ours_cost_goal_counts_only_the_pairs_where_it_beats_every_baseline_and_names_them():
    """Shaped is cheaper than every baseline on the 12 pairs whose target is not reach, and level with Tensor on
    reach targets (the same costs: no difference, p = 1): its cost goal holds on exactly those 12, named."""
    level = {"tensor": 10.0, "matrix": 20.0, "direct": 30.0, "scratch": 40.0}
    cost = {m: (lambda s, t, seed, k, m=m: level[m] + noise(seed, k)) for m in level}
    cost["shaped"] = lambda s, t, seed, k: (10.0 if t == "reach" else 0.0) + noise(seed, k)
    success = {m: (lambda s, t: True) for m in [*level, "shaped"]}
    goal = claims_of(study(cost, success))["(ours) Shaped (ours) cost significantly lower than each"]
    assert (goal.value, goal.corrected, goal.verdict) == (12, 12, "holds")
    assert len(goal.pairs) == 12 and not any(p.endswith("-> Reach") for p in goal.pairs)
    assert measured_text(goal).startswith("12 [12]: ")


def test_a_weak_ordering_passes_uncorrected_but_not_holms_correction_over_the_16_pairs():
    """Direct below Scratch by 0.45 per rollout against unit noise of +-1: p = 0.024 on each pair, under 0.05 but
    over Holm's 0.05 / 16 for the smallest: 16 uncorrected, 0 corrected."""
    level = {"tensor": 0.0, "matrix": 10.0, "direct": 20.0, "scratch": 20.45, "shaped": 0.0}
    cost = {m: (lambda s, t, seed, k, m=m: level[m] + (noise(seed, k) if m == "direct" else 0.0)) for m in level}
    success = {m: (lambda s, t: True) for m in level}
    ordering = claims_of(study(cost, success))["Direct cost significantly lower than Scratch"]
    assert (ordering.value, ordering.corrected, ordering.verdict) == (16, 0, "better on more pairs")
