"""The pictures of an evaluation (rf_world.maps.draw_plan draws the building).

`plot_evaluation` (mission starts): the flown trajectories over the best-heading heat map.
`plot_phones` (several victims per search): one search's tour per method, a panel each: the
flown path, every victim (found, falsely found with a line to the declaration, missed) and
the declarations numbered in their order.
`plot_team` (a team of drones): one search per method, every drone's path in its colour.
`plot_victims` (unknown victims): one plan, many victims, a panel per method. Each victim is
marked where it lay: a green circle when the method found it, an orange diamond with a dashed
line to where the method declared it (a false find), a red cross when the search failed
otherwise (gave up, or never stopped). The start is the white triangle.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from companion.evaluation.starts import Evaluation
from companion.evaluation.victims import UnknownEvaluation

__all__ = ["plot_evaluation", "plot_phones", "plot_team", "plot_victims"]

_STYLE = {"q_policy": {"color": "white", "lw": 2.0, "ls": "-", "label": "Q-policy"},
          "greedy_rss": {"color": "yellow", "lw": 1.4, "ls": "--", "label": "greedy RSS ascent"},
          "shortest": {"color": "red", "lw": 1.2, "ls": ":", "label": "shortest path"}}


def plot_evaluation(ev: Evaluation, path: str | Path, title: str | None = None,
                    max_trajectories: int = 12) -> Path:
    """Write a PNG: the best-heading heat map, the plan, and the flown trajectories.

    With `starts == "all"` the trajectories are those of the mission's own starts and the cells
    are coloured by the Q-policy's outcome instead (path ratio; failures in red).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rf_world.maps import draw_plan

    world = ev.world
    m = world.mission
    spec = world.grid.spec
    rss_map = world.rss_map
    best = np.fmax.reduce(np.asarray(rss_map.rss_dbm), axis=0)  # NaN: no signal
    s = spec.spacing_m
    extent = (spec.x_m[0] - s / 2, spec.x_m[-1] + s / 2, spec.y_m[0] - s / 2, spec.y_m[-1] + s / 2)
    w, h = m.floorplan.size_m
    fig, ax = plt.subplots(figsize=(2.0 + 5.5 * w / max(w, h), 1.0 + 5.5 * h / max(w, h)),
                           dpi=80)
    ax.set_facecolor("#d9d9d9")
    free = world.grid.free
    if ev.starts == "all" and "q_policy" in ev.rows:
        ratio = np.full(spec.shape, np.nan)
        failed = np.zeros(spec.shape, dtype=bool)
        for r in ev.rows["q_policy"]:
            iy, ix = r.start_cell
            if r.success:
                ratio[iy, ix] = r.ratio if r.ratio is not None else 1.0
            else:
                failed[iy, ix] = True
        img = ax.imshow(ratio, origin="lower", extent=extent, cmap="viridis_r", vmin=1.0,
                        vmax=1.5, interpolation="nearest", zorder=1)
        fail_img = np.where(failed, 1.0, np.nan)
        ax.imshow(fail_img, origin="lower", extent=extent, cmap="autumn", vmin=0, vmax=1,
                  interpolation="nearest", zorder=2)
        fig.colorbar(img, ax=ax, label="path / shortest (failures red)", shrink=0.8)
        shown = [world.mission_start]
    else:
        vmax = float(np.nanmax(np.where(free, best, np.nan)))
        img = ax.imshow(np.where(free, best, np.nan), origin="lower", extent=extent,
                        cmap="viridis", vmin=vmax - 80, vmax=vmax, interpolation="nearest",
                        zorder=1)
        fig.colorbar(img, ax=ax, label="RSS, best heading (dBm)", shrink=0.8)
        shown = [f.start for f in next(iter(ev.flights.values()))][:max_trajectories]
    for method, flights in ev.flights.items():
        style = dict(_STYLE.get(method, {"color": "cyan", "lw": 1, "ls": "-", "label": method}))
        label = style.pop("label")
        for f in flights:
            if f.start not in shown:
                continue
            xy = np.array([spec.center(*divmod(st, spec.nx)) for st in f.states])
            ax.plot(xy[:, 0], xy[:, 1], zorder=7, label=label, color=style["color"],
                    lw=style["lw"], ls=style["ls"])
            label = None
            end = "o" if f.success else "x"
            ax.plot(xy[-1, 0], xy[-1, 1], marker=end, color=style["color"], zorder=8,
                    markersize=6, markeredgecolor="black")
    draw_plan(ax, m, legend=False)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    if title is None:
        parts = []
        for k, sm in ev.summaries.items():
            ratio_text = f"{sm.mean_ratio:.3f}" if sm.mean_ratio is not None else "-"
            parts.append(f"{k}: success {sm.success_rate:.1%}, ratio {ratio_text}")
        title = f"{m.name} ({ev.starts} starts)\n" + "\n".join(parts)
    ax.set_title(title, fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


_LABELS = {"q_policy": "Q-policy", "infotaxis": "infotaxis",
           "sa_infotaxis": "space-aware infotaxis", "greedy": "greedy RSS ascent",
           "descent": "expected-distance descent",
           "cell_oracle": "cell policy on the true victim", "shortest": "shortest path"}


def plot_victims(ev: UnknownEvaluation, path: str | Path, *, columns: int = 3) -> Path:
    """Write the PNG (see the module docstring); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rf_world.maps import draw_plan

    mission = ev.mission
    n = len(ev.methods)
    fig, axes, cols = _panels(plt, mission, n, columns)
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


def plot_phones(ev: Any, path: str | Path, *, search: int | None = None,
                columns: int = 3) -> Path:
    """Write the PNG of one search for several phones (the module docstring): `search`, or
    the first in which the main method did not find every victim (else search 0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rf_world.maps import draw_plan

    mission = ev.mission
    main = ev.runs[ev.methods[0]]
    if search is None:
        search = next((r.search for r in main if not r.found_all), 0)
    methods = [m for m in ev.methods if m != "shortest"] or list(ev.methods)
    n = len(methods)
    fig, axes, _cols = _panels(plt, mission, n, columns)
    summaries = ev.summaries()
    xy = ev.plan.xy
    for ax, method in zip(axes.flat, methods, strict=False):
        draw_plan(ax, mission, victim=False, legend=False)
        r = ev.runs[method][search]
        if len(r.cells) > 1:
            pts = xy[list(r.cells)]
            ax.plot(pts[:, 0], pts[:, 1], "-", color="white", lw=1.6, zorder=5)
            ax.plot(pts[:, 0], pts[:, 1], "-", color="#313695", lw=0.8, zorder=5)
        sx, sy = xy[ev.plan.start_cell]
        ax.plot(sx, sy, "^", color="white", markeredgecolor="black", markersize=7, zorder=8)
        order = sorted((v.step, v.tx_id) for v in r.victims if v.step is not None)
        rank = {tx: i + 1 for i, (_s, tx) in enumerate(order)}
        for v in r.victims:
            vx, vy = v.victim_xy
            style = {"found": ("o", "#1a9850"), "false": ("D", "#f46d43"),
                     "missed": ("X", "#d73027")}[v.outcome]
            if v.outcome == "false" and v.declared_xy is not None:
                ax.plot([vx, v.declared_xy[0]], [vy, v.declared_xy[1]], "--", color="#f46d43",
                        lw=0.9, zorder=6)
                ax.plot(*v.declared_xy, "x", color="#f46d43", markersize=6, zorder=7)
            ax.plot(vx, vy, style[0], color=style[1], markersize=7, markeredgecolor="black",
                    markeredgewidth=0.5, zorder=7)
            label = v.tx_id + (f" #{rank[v.tx_id]}" if v.tx_id in rank else "")
            ax.annotate(label, (vx, vy), xytext=(4, 4), textcoords="offset points",
                        fontsize=6, zorder=9)
        s = summaries[method]
        ratio = "-" if r.tour_ratio is None else f"{r.tour_ratio:.2f}"
        ax.set_title(f"{_LABELS.get(method, method)}: tour ratio {ratio}, {r.steps} steps\n"
                     f"over {s['n_searches']} searches: found all {s['found_all_rate']:.0%}, "
                     f"false {s['false_find_rate']:.0%}", fontsize=8)
        ax.tick_params(labelsize=6)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
    handles = [
        plt.Line2D([], [], marker="o", ls="none", color="#1a9850", markeredgecolor="black",
                   label="victim found (#: order declared)"),
        plt.Line2D([], [], marker="D", ls="--", color="#f46d43", markeredgecolor="black",
                   label="false find (x: where declared)"),
        plt.Line2D([], [], marker="X", ls="none", color="#d73027", markeredgecolor="black",
                   label="missed"),
        plt.Line2D([], [], color="#313695", lw=1.2, label="path flown"),
        plt.Line2D([], [], marker="^", ls="none", color="white", markeredgecolor="black",
                   label="start"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False)
    d = ev.draw
    fig.suptitle(f"{mission.name}: search {search} of {len(ev.victim_sets)}, "
                 f"{len(ev.victim_sets[search])} victims, shadowing {d.sigma_db:g} dB, fading "
                 f"{d.fading}, noise {d.noise_db:g} dB, interference "
                 f"{'on' if ev.interference else 'off'}", fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95), h_pad=1.5)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def _panels(plt: Any, mission: Any, n: int, columns: int, *, panel: float = 4.2
            ) -> tuple[Any, Any, int]:
    """A figure of `n` plan panels, `columns` wide at most: (figure, axes, columns)."""
    cols = min(columns, n)
    rows = math.ceil(n / cols)
    w, h = mission.floorplan.size_m
    fig, axes = plt.subplots(rows, cols, squeeze=False, dpi=80,
                             figsize=(panel * cols,
                                      rows * (panel * max(h / w, 0.45) + 0.9) + 1.0))
    return fig, axes, cols


_UAV_COLOURS = ("#1f78b4", "#e31a1c", "#33a02c", "#ff7f00", "#6a3d9a", "#b15928")


def plot_team(ev: Any, path: str | Path, *, search: int = 0, columns: int = 2) -> Path:
    """Write the PNG of one team search: a panel per method (sharing, and alone), each
    drone's path in its colour from its take-off cell, the victims with who found them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rf_world.maps import draw_plan

    mission = ev.mission
    methods = list(ev.methods)
    n = len(methods)
    fig, axes, _cols = _panels(plt, mission, n, columns, panel=4.6)
    summaries = ev.summaries()
    xy = ev.plan.xy
    for ax, method in zip(axes.flat, methods, strict=False):
        draw_plan(ax, mission, victim=False, legend=False)
        r = ev.runs[method][search]
        for u, cells in enumerate(r.cells):
            pts = xy[list(cells)]
            colour = _UAV_COLOURS[u % len(_UAV_COLOURS)]
            ax.plot(pts[:, 0], pts[:, 1], "-", color=colour, lw=1.0, zorder=5,
                    label=f"uav{u + 1}")
            ax.plot(pts[0, 0], pts[0, 1], "^", color=colour, markeredgecolor="black",
                    markersize=6, zorder=8)
        for v, by in zip(r.victims, r.found_by, strict=True):
            style = {"found": ("o", "#1a9850"), "false": ("D", "#f46d43"),
                     "missed": ("X", "#d73027")}[v.outcome]
            ax.plot(*v.victim_xy, style[0], color=style[1], markersize=7,
                    markeredgecolor="black", markeredgewidth=0.5, zorder=7)
            ax.annotate(v.tx_id + ("" if by is None else f" (uav{by})"), v.victim_xy,
                        xytext=(4, 4), textcoords="offset points", fontsize=6, zorder=9)
        s = summaries[method]
        t = "-" if r.time_to_all_s is None else f"{r.time_to_all_s:.0f} s"
        ax.set_title(f"{method}: all found in {t}, near misses {r.near_misses}\n"
                     f"over {s['n_searches']} searches: found all {s['found_all_rate']:.0%}",
                     fontsize=8)
        ax.legend(fontsize=6, loc="upper right")
        ax.tick_params(labelsize=6)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
    fig.suptitle(f"{mission.name}: a team of {ev.uavs}, search {search} of "
                 f"{len(ev.victim_sets)}, {len(ev.victim_sets[search])} victims", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.95), h_pad=1.5)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
