"""The batched engine (tbtl_sim.core.batch) against the sequential one, the reference.

What is asserted here, on fixed random RBF+PD policies (the same every run: both engines are
deterministic): reach, throw and ball-in-cup episodes are identical to the sequential engine's;
casting episodes have the same success and the same cost to 1e-9 (a few contacts with the fixed cup
differ in their last bits); every episode's result is the same
whatever the batch size and the batch mates; evaluators with the batched engine agree with each
other; a lane whose policy outputs NaN ends by the watchdog rule as the sequential engine does.
The large-sample measurement (1000 policies per family) is ``scripts/bench_inprocess.py
--equivalence``.
"""

from dataclasses import replace

import numpy as np
import pytest

from tbtl_learner.core.evaluation import InProcessEvaluator, ProcessPoolEvaluator, RolloutJob
from tbtl_learner.core.policy_classes import policy_class
from tbtl_learner.core.rollout import BatchedRollout, InProcessRollout
from tbtl_sim.core.families import FAMILIES
from tbtl_sim.core.tasks import sample_variants

PC = policy_class("rbf_pd")


def random_policies(count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [PC.repair(PC.default + PC.row_scales * rng.normal(0.0, 1.0, PC.shape))[0] for _ in range(count)]


@pytest.fixture(scope="module")
def engines():
    sequential, batched = InProcessRollout(), BatchedRollout(batch_size=8)
    yield sequential, batched
    sequential.close()
    batched.close()


@pytest.mark.parametrize("family", FAMILIES)
def test_batched_episodes_agree_with_the_sequential_engine(engines, family):
    sequential, batched = engines
    variants, weights = sample_variants(family, 24, seed=11), random_policies(24, seed=FAMILIES.index(family))
    reference = [sequential(v, w).result for v, w in zip(variants, weights)]
    results = [e.result for e in batched(variants, weights)]
    same_cost = [abs(a.cost - b.cost) <= 1e-9 * max(1.0, abs(a.cost)) for a, b in zip(reference, results)]
    if family == "cast":  # a few contacts with the fixed cup differ in the last bits (about 1e-12 in the cost)
        assert [a.success for a in reference] == [b.success for b in results] and all(same_cost)
    else:
        # Everything scored is bit for bit; the ball's end position (end_distance, not in the paper's cost)
        # can differ in its last bit where the ball hangs on the string.
        assert [repr(replace(a, end_distance=0.0)) for a in reference] == \
            [repr(replace(b, end_distance=0.0)) for b in results]
    assert all(np.isclose(a.end_distance, b.end_distance, rtol=1e-9, atol=1e-12, equal_nan=True)
               and a.in_cup_at_end == b.in_cup_at_end for a, b in zip(reference, results))
    assert all(r.ticks == 600 and np.isfinite(r.cost) for r in results)


@pytest.mark.parametrize("family", FAMILIES)
def test_a_result_does_not_depend_on_the_batch_size_or_the_batch_mates(family):
    variants, weights = sample_variants(family, 10, seed=3), random_policies(10, seed=40 + FAMILIES.index(family))
    alone = BatchedRollout(batch_size=1)
    reference = [repr(e.result) for e in alone(variants, weights)]
    alone.close()
    shared = BatchedRollout(batch_size=8)
    for order in ([0, 1, 2, 3, 4, 5, 6, 7, 8, 9], [9, 7, 5, 3, 1], [4, 0]):
        results = shared([variants[i] for i in order], [weights[i] for i in order])
        assert [repr(e.result) for e in results] == [reference[i] for i in order], order
    shared.close()


def test_evaluators_with_the_batched_engine_agree_and_keep_the_job_order():
    jobs = [RolloutJob(v, w) for family in FAMILIES
            for v, w in zip(sample_variants(family, 5, seed=9), random_policies(5, seed=90))]
    jobs.append(RolloutJob(sample_variants("reach", 1, seed=1)[0], np.zeros((6, 2)), "ella"))  # no batch: sequential
    jobs = jobs[::2] + jobs[1::2]  # families interleaved
    local, pool = InProcessEvaluator(engine="batched"), ProcessPoolEvaluator(2, engine="batched")
    try:
        a, b = local.evaluate(jobs), pool.evaluate(jobs)
    finally:
        local.close()
        pool.close()
    assert [repr(r) for r in a] == [repr(r) for r in b]
    assert [r.family for r in a] == [j.variant.family for j in jobs]


def test_a_lane_whose_policy_outputs_nan_ends_as_in_the_sequential_engine(engines):
    sequential, batched = engines
    variants = sample_variants("bic", 3, seed=2)
    bad = PC.default.copy()
    bad[:26] = 1e308  # finite weights, non-finite actions
    weights = [random_policies(1, 5)[0], bad, random_policies(1, 6)[0]]
    with np.errstate(over="ignore", invalid="ignore"):
        reference = [sequential(v, w).result for v, w in zip(variants, weights)]
        results = [e.result for e in batched(variants, weights)]
    assert results[1].ticks == reference[1].ticks == 3 and results[1].fault == reference[1].fault != ""
    assert results[1].cost == reference[1].cost
    assert results[0].ticks == results[2].ticks == 600  # its batch mates run on
