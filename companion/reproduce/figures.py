"""The report's pictures: trajectories over the RSS map, heat maps, learning curves (small PNGs)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from companion.reproduce.cases import Case

__all__ = ["COLOURS", "curve_png", "heatmap_png", "paths_png", "shrink_png"]


def shrink_png(path: Path) -> None:
    """Quantise a PNG to a 256-colour palette, no dithering (a quarter of the bytes)."""
    from PIL import Image

    with Image.open(path) as img:
        small = img.convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE,
                                            dither=Image.Dither.NONE)
    small.save(path, optimize=True)


# Not orange or magenta: draw_plan uses them for windows and doors.
COLOURS = ("white", "cyan", "yellow", "red", "deepskyblue", "lime")


def paths_png(world: Any, flights: dict[str, Any], path: Path, title: str,
              heading: str = "best") -> Path:
    """The flights' cell paths over the best-heading RSS map and the plan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rf_world.maps import draw_plan

    m = world.mission
    spec = world.grid.spec
    best = np.asarray(world.rss_map.rss_dbm).max(axis=0)
    shown = np.where(world.grid.free, best, np.nan)
    s = spec.spacing_m
    extent = (spec.x_m[0] - s / 2, spec.x_m[-1] + s / 2, spec.y_m[0] - s / 2, spec.y_m[-1] + s / 2)
    w, h = m.floorplan.size_m
    fig, ax = plt.subplots(figsize=(1.6 + 5.0 * w / max(w, h), 1.6 + 5.0 * h / max(w, h)),
                           dpi=90)
    ax.set_facecolor("#d9d9d9")
    vmax = float(np.nanmax(shown))
    img = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", vmin=vmax - 80,
                    vmax=vmax, interpolation="nearest", zorder=1)
    fig.colorbar(img, ax=ax, label="RSS, best heading (dBm)", shrink=0.7)
    styles = ("-", "--", ":", "-.", "-", "--")
    for i, (label, f) in enumerate(flights.items()):
        xy = np.array([spec.center(*divmod(st, spec.nx)) for st in f.states])
        ax.plot(xy[:, 0], xy[:, 1], color=COLOURS[i % 6], ls=styles[i % 6], lw=1.8, zorder=7,
                label=f"{label} ({'found' if f.success else f.outcome})")
        ax.plot(xy[-1, 0], xy[-1, 1], marker="o" if f.success else "x", color=COLOURS[i % 6],
                markeredgecolor="black", zorder=8)
    draw_plan(ax, m, legend=False)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), fontsize=7, ncol=2,
              framealpha=0.9)
    ax.set_title(title, fontsize=9)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    shrink_png(path)
    return path


def heatmap_png(mission: Any, world: Any, path: Path, title: str) -> Path:
    from rf_world.maps import plot_heatmap

    plot_heatmap(mission, world.rss_map, path, heading="best", title=title, vmin=-110, vmax=-10)
    shrink_png(path)
    return path


def curve_png(case: Case, path: Path) -> Path:
    from companion.training.curve import plot_learning_curve

    r = case.result
    plot_learning_curve(r.steps, r.returns, r.found, path,
                        title=f"{case.mission.name}, {case.algorithm}, {case.episodes} episodes")
    shrink_png(path)
    return path
