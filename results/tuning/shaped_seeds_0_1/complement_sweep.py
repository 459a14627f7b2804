import json, numpy as np
from tbtl_learner.ros.evaluators import make_evaluator
from tbtl_learner.study.schema import FULL, Scale, learn, seed_targets
from tbtl_learner.study.transfer import study_sources
from pathlib import Path
if __name__ == "__main__":
    scale = Scale(**{**FULL.__dict__, "seeds": (0, 1)})
    ev = make_evaluator("pool", 2)
    try:
        sources, _ = study_sources(scale, ev, ["reach", "throw", "bic"], ("shaped",), Path("out/sources_tune"), log=None)
        rows = []
        for s, t in (("reach", "bic"), ("throw", "cast"), ("bic", "bic")):
            for c in (0.3, 0.6, 1.0):
                res = [learn(seed_targets(t, 4, seed), "shaped", 1500, seed, ev, sources[(s, "rbf_pd")], s_init="best", complement_scale=c) for seed in (0, 1)]
                succ = np.mean([r.success_rate for r in res]); cost = np.mean([r.total_cost / r.rollouts_used for r in res])
                rows.append((s, t, c, succ, cost)); print(f"{s}->{t} complement {c}: success {succ:.0%}, mean cost per rollout {cost:.1f}", flush=True)
    finally:
        ev.close()
