"""The trajectory PNG of a flight, over the plan drawn from the mission YAML (no rf_world)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from companion.flight.mission_file import FlightMission
from companion.policy import GridMeta

__all__ = ["plot_trajectory"]


def plot_trajectory(path: Path, *, mission: FlightMission, grid: GridMeta,
                    trace_xy: Sequence[tuple[float, float]], cells: Sequence[tuple[int, int]],
                    estimate_xy: tuple[float, float] | None, title: str) -> Path:
    """Walls (grey), doors (green), windows (blue), the flown trace, cell centres, the estimate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = mission.size_m
    fig, ax = plt.subplots(figsize=(7.0, 7.0 * h / w + 0.6), dpi=110)
    ax.plot([0, w, w, 0, 0], [0, 0, h, h, 0], color="0.2", lw=3)
    for s in mission.walls:
        ax.plot([s.x0, s.x1], [s.y0, s.y1], color="0.35", lw=2.5, solid_capstyle="butt")
    for op in mission.openings:
        colour = "tab:green" if op.kind == "door" else "tab:blue"
        ax.plot(op.x0, op.y0, marker="s", ms=7, color=colour, label=op.kind)
    if trace_xy:
        xs, ys = zip(*trace_xy, strict=True)
        ax.plot(xs, ys, color="tab:orange", lw=1.0, alpha=0.8, label="flown (telemetry)")
    start_state = grid.state(*grid.cell_of_plan(grid.takeoff_x, grid.takeoff_y))
    centres = [grid.center_plan(start_state)] + [grid.center_plan(grid.state(*c))
                                                 for c in cells]
    cx, cy = zip(*centres, strict=True)
    ax.plot(cx, cy, ".", color="tab:red", ms=3, label="cells reached")
    ax.plot(grid.takeoff_x, grid.takeoff_y, "^", color="k", ms=9, label="take-off")
    if estimate_xy is not None:
        ax.plot(*estimate_xy, "*", color="tab:red", ms=16, label="victim found here")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=True))
    ax.legend(uniq.values(), uniq.keys(), loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_xlim(-1, w + 1)
    ax.set_ylim(-1, h + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
