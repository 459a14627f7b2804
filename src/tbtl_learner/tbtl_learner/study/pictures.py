"""The study's pictures (paper Figs. 3, 4 and 5) from its JSON results; matplotlib's object API."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # the object API: no pyplot state, no backend to choose

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.study.schema import LABELS, NAMES, OURS, PAPER_METHODS, cost_text, mean_of, pair_rows, seed_targets
from tbtl_sim.figures import plot_episode


def _curve(rows: list[dict], grid: np.ndarray, column: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std over runs of a curve column (1: generation mean cost, 2: success), on a rollout grid."""
    values = []
    for r in rows:
        curve = np.array(r["curve"], dtype=float)
        if len(curve):
            values.append(np.interp(grid, curve[:, 0], curve[:, column]))
    values = np.array(values)
    return values.mean(axis=0), values.std(axis=0)


def learning_curves(study: dict, methods, path: Path, column: int = 1, ylabel: str = "mean cost per rollout") -> Path:
    families = study["families"]
    budget = study["scale"]["budget"]
    grid = np.linspace(0, budget, 60)
    fig = Figure(figsize=(3.2 * len(families), 2.6 * len(families)))
    axes = fig.subplots(len(families), len(families), squeeze=False, sharex=True)
    for i, source in enumerate(families):
        for j, target in enumerate(families):
            ax = axes[i][j]
            for label in methods:
                rows = pair_rows(study, source, target, label)
                if rows:
                    mean, std = _curve(rows, grid, column)
                    ax.plot(grid, mean, label=LABELS[label])
                    ax.fill_between(grid, mean - std, mean + std, alpha=0.15)
            ax.set_title(f"{NAMES[source]} -> {NAMES[target]}", fontsize=9)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(ylabel, fontsize=8)
            if i == len(families) - 1:
                ax.set_xlabel("rollouts", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=65)
    return path


def matrix_heatmaps(study: dict, path: Path) -> Path:
    """Fig. 4b: success at the end and total cost per pair, one panel per method (rows: source)."""
    families = study["families"]
    methods = [m for m in (*PAPER_METHODS, *OURS) if m in study["methods"]]
    fig = Figure(figsize=(3.3 * len(methods), 6.4))
    axes = fig.subplots(2, len(methods), squeeze=False)
    totals = {m: np.array([[mean_of(pair_rows(study, s, t, m), "total_cost") for t in families] for s in families])
              for m in methods}
    low = min(np.nanmin(v) for v in totals.values())
    high = max(np.nanmax(v) for v in totals.values())
    for k, m in enumerate(methods):
        success = np.array([[mean_of(pair_rows(study, s, t, m), "success_rate") for t in families] for s in families])
        for row, (data, cmap, vmin, vmax, fmt) in enumerate([
                (success, "Greens", 0.0, 1.0, "{:.0%}"), (totals[m], "viridis_r", low, high, None)]):
            ax = axes[row][k]
            ax.imshow(data, cmap=cmap, vmin=vmin, vmax=vmax)
            for i in range(len(families)):
                for j in range(len(families)):
                    text = fmt.format(data[i, j]) if fmt else cost_text(data[i, j])
                    ax.text(j, i, text, ha="center", va="center", fontsize=8,
                            color="black" if row == 0 else "white")
            ax.set_xticks(range(len(families)), [NAMES[f] for f in families], fontsize=8)
            ax.set_yticks(range(len(families)), [NAMES[f] for f in families], fontsize=8)
            ax.set_title(f"{LABELS[m]}: " + ("success at the end" if row == 0 else "total cost"), fontsize=9)
            ax.set_xlabel("target", fontsize=8)
            ax.set_ylabel("source", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def comparison_bars(comparison: dict, path: Path) -> Path:
    """Fig. 5a,b: average learning cost over the pairs and % of pairs Tensor wins against each competitor
    (``comparison``: :func:`tbtl_learner.study.report.competitor_comparison`)."""
    average, wins = comparison["average_total_cost"], comparison["tensor_wins"]
    methods = list(average)
    fig = Figure(figsize=(9, 3.4))
    a, b = fig.subplots(1, 2)
    a.bar([LABELS[m] for m in methods], [average[m] / 1e3 for m in methods], color="tab:blue")
    a.set_ylabel("average total cost (thousands)")
    a.set_title("average learning cost over the pairs")
    b.bar([LABELS[m] for m in wins], [100 * v for v in wins.values()], color="tab:green")
    b.set_ylim(0, 100)
    b.set_ylabel("% of pairs Tensor has the lower total cost")
    b.set_title("Tensor wins against")
    for ax in (a, b):
        ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def curriculum_curves(curriculum: dict, path: Path) -> Path:
    """Fig. 5c,d: cost and success curves of CL and NC (mean over seeds), in trials of the whole run."""
    runs = curriculum["runs"]
    total = runs[0]["pretrain"] + runs[0]["budget"]
    grid = np.linspace(0, total, 100)
    fig = Figure(figsize=(10, 3.6))
    axes = fig.subplots(1, 2)
    for name, key, columns in (("CL (Reach -> Throw -> BIC)", "curve_cl", (2, 3)), ("NC (BIC only)", "curve_nc", (1, 2))):
        for ax, column in zip(axes, columns):
            values = []
            for r in runs:
                curve = r[key]
                x = np.array([c[0] for c in curve], dtype=float)
                y = np.array([c[column] for c in curve], dtype=float)
                values.append(np.interp(grid, x, y))
            ax.plot(grid, np.mean(values, axis=0), label=name)
    pretrain = runs[0]["pretrain"]
    for ax, label in zip(axes, ("mean cost per rollout (current stage's family)", "success rate (current stage)")):
        ax.axvline(pretrain, color="0.5", linestyle="--", linewidth=1)
        ax.set_xlabel("trials")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[1].axhline(0.9, color="tab:red", linewidth=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def bic_trajectory(study: dict, path: Path) -> Path | None:
    """Fig. 3: a successful ball-in-cup episode of a policy learned by tensor transfer."""
    rows = [r for r in study["runs"] if r["method"] == "tensor" and r["target"] == "bic" and "weights" in r]
    rows.sort(key=lambda r: (r["source"] != "throw", r["seed"]))
    rollout = InProcessRollout()
    try:
        for r in rows:
            for variant, weights in zip(seed_targets("bic", r["targets"], r["seed"]), r["weights"]):
                episode = rollout(variant, np.array(weights))
                if episode.result.success:
                    return plot_episode(episode, variant, path, title=(
                        f"ball-in-cup by tensor transfer from {NAMES.get(r['source'], r['source'])} (seed {r['seed']})\n"
                        f"string {variant.named().get('string_length', float('nan')):.2f} m: "
                        f"cost {episode.result.cost:.1f}, caught at {episode.result.match_time:.2f} s"))
    finally:
        rollout.close()
    return None


def arm_pictures(arm: dict, path: Path) -> Path | None:
    """The arm's bic catch kept by the arm study: the joints against time with their limits, and the task
    plane (flange, commanded motion, ball)."""
    family = arm["families"].get("bic")
    row = next((r for r in family["policies"] if "ticks" in r), None) if family else None
    if row is None:
        return None
    kept = row["ticks"]
    joints = np.array(kept["joints"])
    t = np.arange(len(joints)) / 120.0
    fig = Figure(figsize=(10, 3.8))
    left, right = fig.subplots(1, 2)
    for j in range(joints.shape[1]):
        line, = left.plot(t, joints[:, j], label=f"A{j + 1}")
        left.axhline(family["joint_upper"][j], color=line.get_color(), lw=0.6, ls=":")
        left.axhline(family["joint_lower"][j], color=line.get_color(), lw=0.6, ls=":")
    left.set_xlabel("t (s)")
    left.set_ylabel("joint angle (rad); dotted: limits")
    left.legend(fontsize=7, ncol=4)
    left.grid(alpha=0.3)
    flange, reference, ball = np.array(kept["flange"]), np.array(kept["reference"]), np.array(kept["ball"])
    right.plot(reference[:, 0], reference[:, 1], "k--", lw=1, label="commanded motion")
    right.plot(flange[:, 0], flange[:, 1], lw=1.5, label="flange (arm)")
    right.plot(ball[:, 0], ball[:, 1], lw=1, alpha=0.7, label="ball")
    right.set_aspect("equal")
    right.set_xlabel("x (m)")
    right.set_ylabel("z (m)")
    right.legend(fontsize=7)
    right.grid(alpha=0.3)
    index = family["policies"].index(row)
    fig.suptitle(f"Ball-in-cup on the 7-joint arm: source variant {index}, "
                 f"{'a catch' if row['success'] else 'a miss'} (cost {row['cost']:.0f})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    return path
