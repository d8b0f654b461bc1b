"""The trajectory PNG of a flight, over the plan drawn from the mission YAML (no rf_world)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.patches import Circle, Rectangle

from companion.flight.mission_file import FlightMission
from companion.policy import GridMeta

__all__ = ["plot_trajectory"]


def plot_trajectory(path: Path, *, mission: FlightMission, grid: GridMeta,
                    trace_xy: Sequence[tuple[float, float]], cells: Sequence[tuple[int, int]],
                    estimate_xy: tuple[float, float] | None, title: str,
                    belief: dict[str, Any] | None = None, found_radius_m: float | None = None,
                    victim_xy: tuple[float, float] | None = None,
                    trace_label: str = "flown (telemetry)",
                    home_xy: Sequence[Sequence[float]] | None = None,
                    victims: Sequence[tuple[str, tuple[float, float]]] = (),
                    declarations: Sequence[tuple[str, tuple[float, float]]] = ()) -> Path:
    """Walls (grey), doors (green), windows (blue), the flown trace, cell centres, the estimate
    with its confidence circle (`found_radius_m`), the last belief (`BeliefGrid.json`) as a
    faint heat map, the low-battery way home (`home_xy`, plan metres, if it was flown) and,
    when it is known (SIL), the true victim. The legend is beside the plan, never on it.
    Several phones (SIL): `victims` (id, true (x, y)) and the flight's `declarations` (id,
    estimate), each with its id written beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = mission.size_m
    fig, ax = plt.subplots(figsize=(9.0, 7.0 * h / w + 0.6), dpi=110)
    if belief is not None:
        _belief(ax, belief)
    ax.plot([0, w, w, 0, 0], [0, 0, h, h, 0], color="0.2", lw=3)
    for s in mission.walls:
        ax.plot([s.x0, s.x1], [s.y0, s.y1], color="0.35", lw=2.5, solid_capstyle="butt")
    for op in mission.openings:
        colour = "tab:green" if op.kind == "door" else "tab:blue"
        ax.plot(op.x0, op.y0, marker="s", ms=7, color=colour, label=op.kind)
    if trace_xy:
        xs, ys = zip(*trace_xy, strict=True)
        ax.plot(xs, ys, color="tab:orange", lw=1.0, alpha=0.8, label=trace_label)
    if home_xy:
        hx, hy = zip(*((float(x), float(y)) for x, y in home_xy), strict=True)
        ax.plot(hx, hy, color="tab:blue", lw=2.0, ls="--", alpha=0.8,
                label="way home (low battery)")
    start_state = grid.state(*grid.cell_of_plan(grid.takeoff_x, grid.takeoff_y))
    centres = [grid.center_plan(start_state)] + [grid.center_plan(grid.state(*c))
                                                 for c in cells]
    cx, cy = zip(*centres, strict=True)
    ax.plot(cx, cy, ".", color="tab:red", ms=3, label="cells reached")
    ax.plot(grid.takeoff_x, grid.takeoff_y, "^", color="k", ms=9, label="take-off")
    if estimate_xy is not None:
        ax.plot(*estimate_xy, "*", color="tab:red", ms=16, label="victim found here")
        if found_radius_m is not None:
            ax.add_patch(Circle(estimate_xy, found_radius_m, fill=False, color="tab:red",
                                lw=1.2, ls="--", label=f"found radius {found_radius_m:g} m"))
    if victim_xy is not None:
        ax.plot(*victim_xy, "X", color="tab:green", ms=11, mec="k", mew=0.8,
                label="true victim (SIL)")
    for vid, (x, y) in victims:
        ax.plot(x, y, "X", color="tab:green", ms=11, mec="k", mew=0.8,
                label="true victim (SIL)")
        ax.annotate(vid, (x, y), xytext=(6, 6), textcoords="offset points", fontsize=7,
                    color="darkgreen")
    for vid, (x, y) in declarations:
        ax.plot(x, y, "*", color="tab:red", ms=14, label="declared found")
        if found_radius_m is not None:
            ax.add_patch(Circle((x, y), found_radius_m, fill=False, color="tab:red", lw=1.0,
                                ls="--"))
        ax.annotate(vid, (x, y), xytext=(6, -10), textcoords="offset points", fontsize=7,
                    color="tab:red")
    if belief is not None and belief.get("target") is not None:
        ax.plot(*belief["target"], "+", color="purple", ms=12, mew=2,
                label="belief's last target")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=True))
    if belief is not None:
        uniq["last belief (darker: more likely)"] = Rectangle((0, 0), 1, 1, color="tab:red",
                                                              alpha=0.35)
    ax.legend(uniq.values(), uniq.keys(), loc="upper left", bbox_to_anchor=(1.01, 1.0),
              fontsize=7, framealpha=0.9, borderaxespad=0.0)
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


def _belief(ax: Any, body: dict[str, Any]) -> None:
    """The posterior as a faint heat map under the plan (cells with none left white)."""
    import numpy as np

    from companion.flight.belief_grid import decode_belief

    p = decode_belief(body)
    ny, nx = p.shape
    s = float(body["spacing_m"])
    ox, oy = (float(v) for v in body["origin"])
    peak = float(p.max()) or 1.0
    # The square root keeps a concentrated posterior's shoulders visible.
    ax.imshow(np.ma.masked_less_equal(np.sqrt(p / peak), 0.0), origin="lower", cmap="Reds",
              alpha=0.55,
              vmin=0.0, vmax=1.0, interpolation="nearest", zorder=0,
              extent=(ox - s / 2, ox + (nx - 0.5) * s, oy - s / 2, oy + (ny - 0.5) * s))
