"""The picture of an unknown-victim evaluation: one plan, many victims, a panel per method.

Each victim is marked where it lay: a green circle when the method found it, an orange
diamond with a dashed line to where the method declared it (a false find), a red cross when
the search failed otherwise (gave up, or never stopped). The start is the white triangle.
"""

from __future__ import annotations

import math
from pathlib import Path

from companion.evaluation.unknown import UnknownEvaluation

__all__ = ["plot_unknown"]

_LABELS = {"q_policy": "Q-policy", "infotaxis": "infotaxis",
           "sa_infotaxis": "space-aware infotaxis", "greedy": "greedy RSS ascent",
           "descent": "expected-distance descent",
           "cell_oracle": "cell policy on the true victim", "shortest": "shortest path"}


def plot_unknown(ev: UnknownEvaluation, path: str | Path, *, columns: int = 3) -> Path:
    """Write the PNG (see the module docstring); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rf_world.maps import draw_plan

    mission = ev.mission
    n = len(ev.methods)
    cols = min(columns, n)
    rows = math.ceil(n / cols)
    w, h = mission.floorplan.size_m
    panel = 4.2
    fig, axes = plt.subplots(rows, cols, squeeze=False, dpi=80,
                             figsize=(panel * cols,
                                      rows * (panel * max(h / w, 0.45) + 0.9) + 1.0))
    summaries = ev.summaries()
    for ax, method in zip(axes.flat, ev.methods, strict=False):
        draw_plan(ax, mission, victim=False, legend=False)
        for r in ev.runs[method]:
            vx, vy = r.victim_xy
            if r.success:
                ax.plot(vx, vy, "o", color="#1a9850", markersize=5, markeredgecolor="black",
                        markeredgewidth=0.4, zorder=7)
            elif r.false_find and r.declared_xy is not None:
                dx, dy = r.declared_xy
                ax.plot([vx, dx], [vy, dy], "--", color="#f46d43", lw=0.9, zorder=6)
                ax.plot(vx, vy, "D", color="#f46d43", markersize=4.5, markeredgecolor="black",
                        markeredgewidth=0.4, zorder=7)
                ax.plot(dx, dy, "x", color="#f46d43", markersize=5, zorder=7)
            else:
                ax.plot(vx, vy, "X", color="#d73027", markersize=6, markeredgecolor="black",
                        markeredgewidth=0.4, zorder=7)
        s = summaries[method]
        ax.set_title(f"{_LABELS.get(method, method)}\nsuccess {s['success_rate']:.0%}, "
                     f"false {s['false_find_rate']:.0%}, SPL {s['spl']:.2f}", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.xaxis.label.set_size(7)
        ax.yaxis.label.set_size(7)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
        elif i + cols < n:
            ax.set_xlabel("")  # the panel below carries it
    handles = [
        plt.Line2D([], [], marker="o", ls="none", color="#1a9850", markeredgecolor="black",
                   label="victim found"),
        plt.Line2D([], [], marker="D", ls="--", color="#f46d43", markeredgecolor="black",
                   label="false find (line: where declared)"),
        plt.Line2D([], [], marker="X", ls="none", color="#d73027", markeredgecolor="black",
                   label="not found (gave up / never stopped)"),
        plt.Line2D([], [], marker="^", ls="none", color="white", markeredgecolor="black",
                   label="start"),
        plt.Line2D([], [], color="#ff00ff", lw=3, label="door"),
        plt.Line2D([], [], color="#ff8c00", lw=3, label="window"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False)
    d = ev.draw
    fig.suptitle(f"{mission.name}: {len(ev.victims)} random victims, world seed "
                 f"{ev.world_seed}, shadowing {d.sigma_db:g} dB, fading {d.fading}, "
                 f"noise {d.noise_db:g} dB", fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95), h_pad=1.5)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
