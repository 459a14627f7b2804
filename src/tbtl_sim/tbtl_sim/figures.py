"""Pictures of an episode like the paper's Fig. 3 (matplotlib's object API: no pyplot, no backend to choose)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from tbtl_sim.core.episode import Episode
from tbtl_sim.core.physics import HOME_HEIGHT
from tbtl_sim.core.tasks import TaskVariant

TAUT_COLOUR, SLACK_COLOUR = "tab:red", "tab:green"


def _cup_outline(ax, floor_centre, cup, colour: str, label: str) -> None:
    x, z = floor_centre
    ax.add_patch(Rectangle((x - cup.inner_radius, z), 2 * cup.inner_radius, cup.depth, fill=False,
                           edgecolor=colour, linewidth=2, label=label))


def plot_episode(episode: Episode, variant: TaskVariant, path: str | Path, title: str = "") -> Path:
    """Write a PNG: end-effector path, ball path (red where the string is taut, green where slack),
    string snapshots, and the cup/basket/target; returns the path written."""
    traj, result = episode.trajectory, episode.result
    spec = variant.spec
    fig = Figure(figsize=(7, 5.5), dpi=110)  # no pyplot: no global backend, no window, nothing to close
    ax = fig.subplots()
    ee = traj.ee_position
    ax.plot(ee[:, 0], ee[:, 1], color="tab:blue", linewidth=1.5, label="end-effector")
    ax.plot(ee[0, 0], ee[0, 1], "o", color="tab:blue", markersize=5)
    end = len(traj.times) - 1
    if result.heights_matched:
        end = min(end, int(np.ceil(result.match_time / (traj.times[1] - traj.times[0]))) + 20)
    if np.isfinite(traj.ball_position).all():
        ball = traj.ball_position[: end + 1]
        taut = traj.string_taut[: end + 1]
        has_string = np.isfinite(traj.string_stretch).any()
        for k in range(len(ball) - 1):
            colour = (TAUT_COLOUR if taut[k] else SLACK_COLOUR) if has_string else "tab:orange"
            ax.plot(ball[k : k + 2, 0], ball[k : k + 2, 1], color=colour, linewidth=1.2)
        if has_string:
            for k in np.linspace(0, end, 9).astype(int):
                ax.plot([ee[k, 0], ball[k, 0]], [ee[k, 1], ball[k, 1]], color="0.6", linewidth=0.6)
            ax.plot([], [], color=TAUT_COLOUR, label="ball, string taut")
            ax.plot([], [], color=SLACK_COLOUR, label="ball, string slack")
        else:
            ax.plot([], [], color="tab:orange", label="ball")
    k = end
    if result.heights_matched:
        k = min(int(round(result.match_time / (traj.times[1] - traj.times[0]))), len(ee) - 1)
    goal = spec.goal(variant.named(), ee[k])
    if goal.cup is None:  # a target point and its success radius
        ax.plot(*goal.position, "*", color="tab:purple", markersize=14, label=goal.label)
        ax.add_patch(Circle(goal.position, goal.radius, color="tab:purple", fill=False))
    else:
        moved = " (at t_m)" if spec.cup_on_effector and result.heights_matched else ""
        _cup_outline(ax, goal.position, goal.cup, "black", goal.label + moved)
    ax.axhline(-HOME_HEIGHT, color="0.3", linewidth=1)
    params = ", ".join(f"{n}={v:.3g}" for n, v in variant.named().items())
    outcome = "success" if result.success else "miss"
    ax.set_title(title or f"{variant.family}: {params}\n{outcome}, cost {result.cost:.2f}, miss {result.miss_distance:.3f} m")
    ax.set_xlabel("x (m, from home)")
    ax.set_ylabel("z (m, from home)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    return path
