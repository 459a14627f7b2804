"""Main job (for now): demonstrate, imitate and roll out every skill family; write pictures and a report.

For each family: computed demonstrations of its source variants (``tbtl_learner.demonstrations``),
a least-squares imitation fit of Theta to each, and a rollout of each fitted policy. Writes
``<out>/<family>.png`` (the first source variant's imitation rollout, like the paper's Fig. 3),
``<out>/imitation.json`` (success per variant, rates, episodes per second) and prints progress.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from tbtl_learner.demonstrations import demonstrate, fit_theta, replay
from tbtl_learner.rollout import InProcessRollout
from tbtl_sim.figures import plot_episode
from tbtl_sim.physics import ArmWorld
from tbtl_sim.tasks import FAMILIES, SOURCE_COUNT, source_variants


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    parser.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES)
    parser.add_argument("--variants", type=int, default=SOURCE_COUNT, help="source variants per family (default 16)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    world = ArmWorld()
    rollout = InProcessRollout()
    report: dict = {"variants_per_family": args.variants, "families": {}}
    for family in args.families:
        started = time.perf_counter()
        rows, fitted = [], []
        variants = source_variants(family, args.variants)
        for i, variant in enumerate(variants):
            demo = demonstrate(variant, world, seed=i)
            demo_result = replay(world, demo).result
            fitted.append(fit_theta(demo, world.config))
            episode = rollout(variant, fitted[-1])
            rows.append({
                "parameters": variant.named(),
                "demonstration_success": bool(demo_result.success),
                "imitation_success": bool(episode.result.success),
                "imitation_cost": episode.result.cost,
                "imitation_miss_m": None if np.isnan(episode.result.miss_distance) else episode.result.miss_distance,
            })
            if i == 0:
                picture = plot_episode(episode, variant, out / f"{family}.png")
            print(f"[{family}] variant {i + 1}/{len(variants)}: imitation "
                  f"{'success' if episode.result.success else 'miss'} (cost {episode.result.cost:.2f})", flush=True)
        # Throughput of plain policy rollouts of this family, measured on the fitted policies.
        t0 = time.perf_counter()
        n = 20
        for k in range(n):
            rollout(variants[k % len(variants)], fitted[k % len(variants)])
        episodes_per_second = n / (time.perf_counter() - t0)
        summary = {
            "demonstration_success_rate": float(np.mean([r["demonstration_success"] for r in rows])),
            "imitation_success_rate": float(np.mean([r["imitation_success"] for r in rows])),
            "episodes_per_second": episodes_per_second,
            "wall_time_s": time.perf_counter() - started,
            "picture": str(picture),
            "variants": rows,
        }
        report["families"][family] = summary
        print(f"[{family}] imitation success {summary['imitation_success_rate']:.0%} of {len(rows)}, "
              f"{episodes_per_second:.0f} episodes/s, picture {picture}", flush=True)
    (out / "imitation.json").write_text(json.dumps(report, indent=2))
    print(f"wrote {out / 'imitation.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
