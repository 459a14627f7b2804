"""The study's report: each paper claim next to our measurement, and the pictures (Figs. 3, 4, 5).

``write_report(folder)`` reads ``transfer.json`` and ``curriculum.json`` written by
``python -m tbtl_learner.study`` and writes ``REPORT.md`` plus PNGs into the same folder.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # the object API: no pyplot state, no backend to choose

from tbtl_learner.core.rollout import InProcessRollout
from tbtl_learner.study.schema import COMPETITORS, LABELS, NAMES, OURS, PAPER_METHODS, pair_rows, seed_targets
from tbtl_sim.figures import plot_episode


def cost_text(value: float) -> str:
    """A total cost, three significant figures: -1.10M, -16.2k, 312."""
    if not np.isfinite(value):
        return "n/a"
    for unit, size in (("M", 1e6), ("k", 1e3)):
        if abs(value) >= size:
            return f"{value / size:.3g}{unit}"
    return f"{value:.3g}"


def _mean(rows: list[dict], key: str) -> float:
    return float(np.mean([r[key] for r in rows])) if rows else float("nan")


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
    totals = {m: np.array([[_mean(pair_rows(study, s, t, m), "total_cost") for t in families] for s in families])
              for m in methods}
    low = min(np.nanmin(v) for v in totals.values())
    high = max(np.nanmax(v) for v in totals.values())
    for k, m in enumerate(methods):
        success = np.array([[_mean(pair_rows(study, s, t, m), "success_rate") for t in families] for s in families])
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


def comparison_bars(study: dict, path: Path) -> tuple[Path, dict]:
    """Fig. 5a,b: average learning cost over the pairs and % of pairs Tensor wins against each competitor."""
    families = study["families"]
    pairs = [(s, t) for s in families for t in families]
    methods = [m for m in ("tensor", *COMPETITORS) if m in study["methods"]]
    average = {m: float(np.nanmean([_mean(pair_rows(study, s, t, m), "total_cost") for s, t in pairs])) for m in methods}
    wins = {}
    for m in methods[1:]:
        won = [_mean(pair_rows(study, s, t, "tensor"), "total_cost") < _mean(pair_rows(study, s, t, m), "total_cost")
               for s, t in pairs]
        wins[m] = float(np.mean(won))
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
    return path, {"average_total_cost": average, "tensor_wins": wins}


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


def ordering_holds(study: dict, source: str, target: str) -> bool:
    totals = [_mean(pair_rows(study, source, target, m), "total_cost") for m in ("tensor", "matrix", "direct", "scratch")]
    return all(a < b for a, b in zip(totals, totals[1:]))


def write_report(folder: str | Path) -> Path:
    folder = Path(folder)
    transfer = json.loads((folder / "transfer.json").read_text())
    curriculum_path = folder / "curriculum.json"
    curriculum = json.loads(curriculum_path.read_text()) if curriculum_path.exists() else None
    families = transfer["families"]
    scale = transfer["scale"]
    methods = [m for m in PAPER_METHODS if m in transfer["methods"]]
    pairs = [(s, t) for s in families for t in families]
    ours = [m for m in OURS if m in transfer["methods"]]
    curves = methods + ours
    pictures = [learning_curves(transfer, curves, folder / "fig4a_learning_curves.png"),
                learning_curves(transfer, curves, folder / "fig4a_success_curves.png", 2, "success rate"),
                matrix_heatmaps(transfer, folder / "fig4b_success_and_total_cost.png")]
    comparison = None
    if any(m in transfer["methods"] for m in COMPETITORS) and "tensor" in transfer["methods"]:
        bars, comparison = comparison_bars(transfer, folder / "fig5ab_comparison.png")
        pictures.append(bars)
        pictures.append(learning_curves(transfer, ["tensor", *[m for m in COMPETITORS if m in transfer["methods"]]],
                                        folder / "fig5a_competitor_curves.png"))
    trajectory = bic_trajectory(transfer, folder / "fig3_bic_tensor_transfer.png")
    if trajectory:
        pictures.insert(0, trajectory)
    if curriculum:
        pictures.append(curriculum_curves(curriculum, folder / "fig5cd_curriculum.png"))

    quick = scale.get("name") == "quick"
    lines = [
        "# Reproduction report: tensor-based knowledge transfer across skill categories",
        "",
        "Generated by `python -m tbtl_learner.study report` from the JSON results in this folder.",
        "" if not quick else "**This is the `--quick` smoke scale: the numbers say nothing about the method.**",
        "",
        "## Set-up",
        f"- Families: {', '.join(NAMES[f] for f in families)}; {scale['sources']} source variants per family; "
        f"{scale['targets']} target variants per run (seed s learns targets s*{scale['targets']}.."
        f"s*{scale['targets']}+{scale['targets'] - 1} of the family's 50).",
        f"- Budget: {scale['budget']} rollouts per run (all targets together), seeds {list(scale['seeds'])}; "
        "every method the same budget, targets and seeds.",
        "- Sources: RBF+PD = imitation fits of computed demonstrations; ELLA / RBF-ELLA / FCNN = behavioural "
        "clones of those (their success on their own tasks below).",
        f"- Wall time: transfer study {transfer['wall_s'] / 60:.1f} min"
        + (f", curriculum {curriculum['wall_s'] / 60:.1f} min" if curriculum else "")
        + f" on {transfer.get('machine', 'an unrecorded machine')}.",
        "- Reproduce: `bash scripts/reproduce.sh` (full) or `bash scripts/reproduce.sh --quick`.",
        "",
        "Source policies, success on their own source tasks:",
        "",
        "| family | " + " | ".join(transfer["source_success"][families[0]]) + " |",
        "|---|" + "---|" * len(transfer["source_success"][families[0]]),
    ]
    for f in families:
        lines.append(f"| {NAMES[f]} | " + " | ".join(f"{v:.0%}" for v in transfer["source_success"][f].values()) + " |")
    table = methods + ours
    lines += ["", "## 1. Transfer matrix (Sec. 4.2, Fig. 4)", "",
              "Success at the end (mean over seeds and targets) / total cost during learning (mean over seeds; "
              "lower is better; rewards make costs negative).", "",
              "| source -> target | " + " | ".join(LABELS[m] for m in table) + " | Tensor < Matrix < Direct < Scratch |",
              "|---|" + "---|" * (len(table) + 1)]
    reached = {m: 0 for m in ("tensor", *ours) if m in table}
    ordered = 0
    for s, t in pairs:
        cells = []
        for m in table:
            rows = pair_rows(transfer, s, t, m)
            cells.append(f"{_mean(rows, 'success_rate'):.0%} / {cost_text(_mean(rows, 'total_cost'))}")
        holds = ordering_holds(transfer, s, t) if len(methods) == 4 else False
        ordered += holds
        for m in reached:
            reached[m] += _mean(pair_rows(transfer, s, t, m), "success_rate") >= 0.9
        lines.append(f"| {NAMES[s]} -> {NAMES[t]} | " + " | ".join(cells) + f" | {'yes' if holds else 'no'} |")
    scratch = {t: _mean(pair_rows(transfer, families[0], t, "scratch"), "success_rate") for t in families}

    def lower(a: str, b: str) -> int:
        return sum(_mean(pair_rows(transfer, s, t, a), "total_cost") < _mean(pair_rows(transfer, s, t, b), "total_cost")
                   for s, t in pairs)

    lines += ["", "| paper claim / our goal | measured |", "|---|---|",
              f"| Tensor reaches >= 90% success on every pair | {reached['tensor']} of {len(pairs)} pairs |",
              f"| total cost Tensor < Matrix < Direct < Scratch on >= 12 of 16 pairs | {ordered} of {len(pairs)} pairs |",
              f"| (pairwise) total cost Tensor < Matrix / < Direct / < Scratch | {lower('tensor', 'matrix')} / "
              f"{lower('tensor', 'direct')} / {lower('tensor', 'scratch')} of {len(pairs)} pairs |",
              "| Scratch succeeds on reach and throw, mostly fails BIC and casting | "
              + ", ".join(f"{NAMES[t]} {v:.0%}" for t, v in scratch.items()) + " |"]
    for m in ours:
        name = LABELS[m].removesuffix(" (ours)")
        lines += [f"| (ours) {name} reaches >= 90% success | {reached[m]} of {len(pairs)} pairs |",
                  f"| (ours) {name} has a lower total cost than Tensor | {lower(m, 'tensor')} of {len(pairs)} pairs |",
                  f"| (ours) total cost {name} < Matrix / < Direct / < Scratch | {lower(m, 'matrix')} / "
                  f"{lower(m, 'direct')} / {lower(m, 'scratch')} of {len(pairs)} pairs |"]
    if comparison:
        lines += ["", "## 2. Comparative analysis (Sec. 4.3, Fig. 5a,b)", "",
                  "Each competitor with its matrix transfer from its own (cloned) sources, on the same pairs.", "",
                  "| method | average total cost | Tensor wins (lower total cost) |", "|---|---|---|"]
        for m, v in comparison["average_total_cost"].items():
            win = comparison["tensor_wins"].get(m)
            lines.append(f"| {LABELS[m]} | {cost_text(v)} | {'-' if win is None else f'{win:.0%} of pairs'} |")
        lines += ["", "Goal: Tensor wins >= 80% against each: "
                  + ", ".join(f"{LABELS[m]} {v:.0%}" for m, v in comparison["tensor_wins"].items()) + "."]
    if curriculum:
        runs = curriculum["runs"]
        lines += ["", "## 3. Curriculum (Sec. 4.4, Fig. 5c,d)", "",
                  f"CL: Reach -> Throw ({runs[0]['pretrain']} pretraining trials split evenly, multi-task RL from a "
                  f"random latent basis, then tensor transfer), then {runs[0]['budget']} on BIC; NC: "
                  f"{runs[0]['pretrain'] + runs[0]['budget']} trials on BIC from a random latent basis; "
                  f"{runs[0]['targets']} targets per family; no demonstrations.", "",
                  "| seed | CL BIC success | CL first >= 90% at trial | NC BIC success | NC first >= 90% at trial | "
                  "BIC total cost, last stage: CL vs NC (same trials) |", "|---|---|---|---|---|---|"]
        for r in runs:
            lines.append(f"| {r['seed']} | {r['cl_success']:.0%} | {r['cl_first_90_at'] or 'not reached'} | "
                         f"{r['nc_success']:.0%} | {r['nc_first_90_at'] or 'not reached'} | "
                         f"{cost_text(r['cl_last_stage_cost'])} vs {cost_text(r['nc_cost_same_trials'])} |")
        reached = sum(r["cl_first_90_at"] is not None for r in runs)
        lines += ["", f"Goal: CL reaches >= 90% BIC success within the trials: {reached} of {len(runs)} seeds."]
    validation_path = folder / "validation.json"
    if validation_path.exists():
        v = json.loads(validation_path.read_text())
        lines += ["", "## Validation over ROS", "",
                  f"{v['count']} learned Tensor / Tensor-best / Tensor-wide policies, drawn at random, re-run on "
                  f"a sim_node + policy_node pair (lockstep): {v['equal']} of {v['count']} have exactly the in-process cost "
                  f"({sum(e['success_ros'] for e in v['episodes'])} succeed over ROS). `python -m "
                  "tbtl_learner.study validate`."]
    lines += ["", "## Pictures", ""] + [f"- [{p.name}]({p.name})" for p in pictures] + [""]
    path = folder / "REPORT.md"
    path.write_text("\n".join(lines))
    return path
