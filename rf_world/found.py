"""The refusal of a search that cannot end: no free cell reaches the found threshold.

Every command that searches calls `require_found(mission, rss_map)` before it starts (once
per victim where the victim is unknown) and exits 2 on `NoFoundCellError`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rf_world.errors import NoFoundCellError
from rf_world.grid import ACTION_NAMES, GridSpec, SearchGrid
from rf_world.mission import Mission

__all__ = ["NoFoundCellError", "require_found"]


def require_found(mission: Mission, rss_map: Any) -> None:
    """Raise `NoFoundCellError` (threshold, best reading, where) when no free cell of
    `rss_map` reaches the threshold at any heading.

    `rss_map`: an `rf_world.maps.RssMap` or alike (`rss_dbm` [H, ny, nx], `found`,
    `threshold_dbm`; `free`, `x_m`, `y_m` taken from the mission's grid when absent).
    """
    free_or_none = getattr(rss_map, "free", None)
    free = np.asarray(SearchGrid(mission).free if free_or_none is None else free_or_none,
                      dtype=bool)
    if (np.asarray(rss_map.found, dtype=bool) & free).any():
        return
    rss = np.where(free[None], np.asarray(rss_map.rss_dbm, dtype=np.float64), np.nan)
    threshold = float(rss_map.threshold_dbm)
    if not np.isfinite(rss).any():
        raise NoFoundCellError(mission.name, threshold, None, None, None, None)
    h, iy, ix = np.unravel_index(int(np.nanargmax(rss)), rss.shape)
    heading = ACTION_NAMES[int(h)] if rss.shape[0] == len(ACTION_NAMES) else "omni"
    x_m, y_m = getattr(rss_map, "x_m", None), getattr(rss_map, "y_m", None)
    if x_m is None or y_m is None:
        spec = GridSpec.for_mission(mission)
        x_m, y_m = spec.x_m, spec.y_m
    raise NoFoundCellError(mission.name, threshold, float(rss[h, iy, ix]), float(x_m[ix]),
                           float(y_m[iy]), heading)
