"""The PNG of a generated plan: `rf_world.maps.draw_plan` with walls coloured by material."""

from __future__ import annotations

import os
from pathlib import Path

from rf_world.geometry import FloorPlanGeometry
from rf_world.maps import draw_plan, place_legend
from rf_world.mission import Mission

__all__ = ["MATERIAL_COLOURS", "plot_plan"]

MATERIAL_COLOURS = {
    "concrete": "#4d4d4d",
    "brick": "#b0452a",
    "plasterboard": "#6f9fd8",
    "wood": "#9a6b32",
    "glass": "#ff8c00",
}
_THICK_M = 0.5  # slabs at least this thick (racks) are drawn to scale as filled rectangles


def plot_plan(mission: Mission, path: str | os.PathLike[str], *, dpi: int = 80) -> Path:
    """Write the plan of `mission` (walls by material, doors, windows, start, victims)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    w, h = mission.floorplan.size_m
    fig, ax = plt.subplots(figsize=(1.5 + 7.0 * w / max(w, h), 1.2 + 7.0 * h / max(w, h)),
                           dpi=dpi)
    # draw_plan's fixed-width lines would overflow slabs drawn to scale: leave those out.
    thin = [wl.model_dump(by_alias=True) for wl in mission.floorplan.walls
            if wl.thickness_m < _THICK_M]
    draw_plan(ax, mission.with_changes(floorplan={"walls": thin}), legend=False)
    for v in mission.victims[1:]:  # draw_plan draws the first
        if v.position is not None:
            ax.plot(*v.position, marker="*", markersize=14, color="red",
                    markeredgecolor="white", linestyle="none", zorder=6)
    if len(mission.victims) > 1:
        for vid, v in zip(mission.victim_ids(), mission.victims, strict=True):
            if v.position is not None:
                ax.annotate(vid, v.position, xytext=(6, 6), textcoords="offset points",
                            fontsize=7, color="red", zorder=7)
    geo = FloorPlanGeometry(mission.floorplan)
    used: list[str] = []
    for piece, corners in zip([p for p in geo.pieces if p.blocks_flight],
                              geo.wall_rectangles, strict=True):
        if piece.kind == 2:
            continue  # window panes: draw_plan's colour
        colour = MATERIAL_COLOURS[piece.material]
        if piece.material not in used:
            used.append(piece.material)
        if piece.thickness_m >= _THICK_M:
            ax.add_patch(Polygon(corners, closed=True, facecolor=colour, edgecolor=colour,
                                 linewidth=0.5, zorder=4.5))
        else:  # over draw_plan's black line, with its width and caps
            ax.plot((piece.a[0], piece.b[0]), (piece.a[1], piece.b[1]), color=colour,
                    linewidth=1.2 + 6.0 * piece.thickness_m, solid_capstyle="projecting",
                    zorder=4.5)
    for material in sorted(used, key=list(MATERIAL_COLOURS).index):
        ax.plot([], [], color=MATERIAL_COLOURS[material], linewidth=3, label=material)
    ax.set_title(mission.name, fontsize=9)
    place_legend(ax)
    path = Path(path)
    fig.savefig(path, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return path
