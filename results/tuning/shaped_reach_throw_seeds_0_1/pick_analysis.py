"""The pick's rollouts (Shaped with guard) on seeds 0-1, every pair, beside each target's final success."""
import json
from pathlib import Path

import numpy as np

from tbtl_learner.core.learning import SHAPED_OPTIONS, LearnConfig, TransferLearner
from tbtl_learner.ros.evaluators import make_evaluator
from tbtl_learner.study.schema import FULL, Scale, seed_targets
from tbtl_learner.study.transfer import study_sources
from tbtl_sim.core.families import FAMILIES


class Spy:
    def __init__(self, inner):
        self.inner, self.results = inner, []

    def evaluate(self, jobs):
        r = self.inner.evaluate(jobs)
        self.results = r
        return r


if __name__ == "__main__":
    scale = Scale(**{**FULL.__dict__, "seeds": (0, 1)})
    final = {}
    for line in open("results/tuning/shaped_guard_seeds_0_1/runs.jsonl"):
        r = json.loads(line)
        if r["variant"] == "guard":
            final[(r["source"], r["target"], r["seed"])] = r["final_success"]
    evaluator = make_evaluator("pool", 2)
    out = []
    try:
        sources, _ = study_sources(scale, evaluator, FAMILIES, ("shaped",), Path("out/sources"), log=print)
        for target in FAMILIES:
            for source in FAMILIES:
                for seed in (0, 1):
                    variants = seed_targets(target, scale.targets, seed)
                    learner = TransferLearner(variants, LearnConfig(method="shaped", budget=scale.budget, seed=seed,
                                                                    **{**SHAPED_OPTIONS, "guard": True}),
                                              sources[(source, "rbf_pd")])
                    spy = Spy(evaluator)
                    learner.step(spy)
                    n = len(learner._choices[0])
                    res = spy.results
                    for t in range(len(variants)):
                        rs = res[t * n:(t + 1) * n]
                        task = np.array([x.task_cost for x in rs])
                        cost = np.array([x.cost for x in rs])
                        succ = np.array([x.success for x in rs])
                        out.append({"source": source, "target": target, "seed": seed, "t": t,
                                    "task": task.tolist(), "cost": cost.tolist(), "success": succ.tolist(),
                                    "from_default": bool(learner.from_default[t]),
                                    "pick": int(np.flatnonzero((learner._picked == learner.task_weights[t]).all(axis=1))[0]),
                                    "final": final.get((source, target, seed), [None] * 4)[t]})
                    print(source, target, seed, flush=True)
    finally:
        evaluator.close()
    Path("results/tuning/shaped_reach_throw_seeds_0_1/picks.json").write_text(json.dumps(out))
