"""A validation sample of the study over ROS: learned policies re-run on real sim and policy nodes.

The transfer study learns with the process pool; this starts a sim_node + policy_node pair as
processes (lockstep, on the caller's ``ROS_DOMAIN_ID``), runs a sample of the learned Tensor,
Tensor-best and Tensor-wide policies through the :class:`~tbtl_learner.ros.ros_evaluator.RosEvaluator`
and compares each cost with the in-process cost of the same weights (they must be equal bit for
bit) and with the cost the study recorded (the study stores weights rounded to 1e-6, so that one
may differ a little). Writes ``validation.json`` next to the study.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import rclpy

from tbtl_learner.core.evaluation import InProcessEvaluator, RolloutJob
from tbtl_learner.ros.commander import init_context
from tbtl_learner.ros.processes import NodeProcesses
from tbtl_learner.ros.ros_evaluator import RosEvaluator
from tbtl_learner.study.schema import seed_targets


def validate_over_ros(folder: str | Path, sample: int = 8, logs: str | Path = "out/validation_logs", log=print) -> dict:
    """Re-run up to ``sample`` learned policies over ROS and in-process; the costs must be equal.
    The nodes' logs go to ``logs``."""
    folder = Path(folder)
    study = json.loads((folder / "transfer.json").read_text())
    picks = []
    for row in study["runs"]:
        if "weights" in row:
            for variant, weights, cost in zip(seed_targets(row["target"], row["targets"], row["seed"]),
                                              row["weights"], row["final_costs"]):
                picks.append((row, variant, np.array(weights), cost))
    rng = np.random.default_rng(0)
    chosen = [picks[i] for i in sorted(rng.choice(len(picks), size=min(sample, len(picks)), replace=False))]
    logs = Path(logs)
    logs.mkdir(parents=True, exist_ok=True)
    nodes = NodeProcesses()
    nodes.start("sim_node", "tbtl_sim.ros.sim_node", logs / "sim_node.log")
    nodes.start("policy_node", "tbtl_policy.ros.policy_node", logs / "policy_node.log", "-p", "use_sim_time:=true")
    context = init_context()
    started = time.perf_counter()
    try:
        evaluator = RosEvaluator(context=context, server_timeout=60.0)
        try:
            results = evaluator.evaluate([RolloutJob(variant, w) for _, variant, w, _ in chosen])
        finally:
            evaluator.close()
    finally:
        rclpy.try_shutdown(context=context)
        nodes.stop()
    local = InProcessEvaluator(engine="sequential")  # the engine the sim node runs
    in_process = local.evaluate([RolloutJob(variant, w) for _, variant, w, _ in chosen])
    local.close()
    episodes = []
    for (row, variant, _, recorded), result, reference in zip(chosen, results, in_process):
        episodes.append({"source": row["source"], "target": row["target"], "method": row["method"], "seed": row["seed"],
                         "parameters": variant.named(), "cost_ros": result.cost, "cost_in_process": reference.cost,
                         "cost_study": float(recorded), "equal": result.cost == reference.cost,
                         "success_ros": bool(result.success)})
        if log:
            log(f"[ros] {row['source']} -> {row['target']} {row['method']} seed {row['seed']}: cost over ROS "
                f"{result.cost:.6f}, in-process {reference.cost:.6f} (study {float(recorded):.6f})")
    summary = {"episodes": episodes, "equal": sum(e["equal"] for e in episodes), "count": len(episodes),
               "wall_s": time.perf_counter() - started}
    (folder / "validation.json").write_text(json.dumps(summary, indent=1))
    if log:
        log(f"ROS validation: {summary['equal']} of {summary['count']} learned policies have the in-process cost "
            "over ROS, bit for bit")
    return summary
