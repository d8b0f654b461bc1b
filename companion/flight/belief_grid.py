"""The searcher's belief as the ground sees it: the posterior on the flight's grid, quantised.

A searcher may expose its posterior (none has to: the cell policies have none). Either
`searcher.belief()` returns `(xy [V, 2] plan metres, p [V], target (x, y) or None)`, or the
searcher has a `core` holding `cand_xy`, `p` and `target` (the candidates' index), as the
belief searchers of `companion.search.searchers` do. The posterior is put on the flight's grid
(one value per navigation cell, 0 where no candidate is), scaled so that its largest value is
255 and sent as base64 bytes, row by row from the south (`sar/<uav>/belief`, `BeliefGrid.json`).
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.policy import GridMeta

__all__ = ["BeliefGrid", "belief_grid", "decode_belief"]


@dataclass(frozen=True)
class BeliefGrid:
    """The posterior on a grid: `u8[iy, ix]` = round(255 * p / p_max) at cell (iy, ix)."""

    grid: GridMeta
    u8: NDArray[np.uint8]
    p_max: float
    target_xy: tuple[float, float] | None

    def json(self) -> dict[str, Any]:
        """The `sar/<uav>/belief` payload (without its time `t`)."""
        g = self.grid
        return {"origin": [round(g.origin_x, 3), round(g.origin_y, 3)],
                "spacing_m": g.spacing_m, "shape": [g.ny, g.nx], "p_max": self.p_max,
                "encoding": "u8-base64", "data": base64.b64encode(self.u8.tobytes()).decode(),
                "target": None if self.target_xy is None else
                [round(self.target_xy[0], 3), round(self.target_xy[1], 3)]}


def belief_grid(searcher: object, grid: GridMeta) -> BeliefGrid | None:
    """The searcher's posterior on `grid`, or None when it has none to show."""
    found = _posterior(searcher)
    if found is None:
        return None
    xy, p, target = found
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) != len(p) or not len(p):
        return None
    cells = np.zeros(grid.shape, dtype=np.float64)
    ix = np.clip(np.rint((xy[:, 0] - grid.origin_x) / grid.spacing_m), 0, grid.nx - 1)
    iy = np.clip(np.rint((xy[:, 1] - grid.origin_y) / grid.spacing_m), 0, grid.ny - 1)
    np.add.at(cells, (iy.astype(np.int64), ix.astype(np.int64)), np.nan_to_num(p))
    p_max = float(cells.max())
    if not (math.isfinite(p_max) and p_max > 0):
        return None
    u8 = np.rint(cells * (255.0 / p_max)).astype(np.uint8)
    return BeliefGrid(grid, u8, p_max, target)


def mass_near(searcher: object, x: float, y: float, radius_m: float) -> float | None:
    """The searcher's posterior mass within `radius_m` (horizontal) of plan (x, y); None when
    it shows no posterior."""
    found = _posterior(searcher)
    if found is None:
        return None
    xy, p, _ = found
    total = float(p.sum())
    if not total > 0:
        return None
    near = np.hypot(xy[:, 0] - x, xy[:, 1] - y) <= radius_m + 1e-9
    return float(p[near].sum() / total)


def decode_belief(body: dict[str, Any]) -> NDArray[np.float64]:
    """[ny, nx] posterior (approximately: quantised) of a `BeliefGrid.json` payload."""
    ny, nx = body["shape"]
    raw = np.frombuffer(base64.b64decode(body["data"]), dtype=np.uint8)
    return raw.reshape(ny, nx).astype(np.float64) * (float(body["p_max"]) / 255.0)


def _posterior(searcher: object
               ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                          tuple[float, float] | None] | None:
    method = getattr(searcher, "belief", None)
    if callable(method):
        got = method()
        if got is None:
            return None
        xy, p, target = got
        return (np.asarray(xy, dtype=np.float64), np.asarray(p, dtype=np.float64),
                None if target is None else (float(target[0]), float(target[1])))
    core = getattr(searcher, "core", None)
    cand_xy = getattr(core, "cand_xy", None)
    p = getattr(core, "p", None)
    if cand_xy is None or p is None:
        return None
    xy = np.asarray(cand_xy, dtype=np.float64)
    t = int(getattr(core, "target", -1))
    target = (float(xy[t, 0]), float(xy[t, 1])) if 0 <= t < len(xy) else None
    return xy, np.asarray(p, dtype=np.float64), target
