"""Warehouses: a hall of pallet racks in rows with aisles, an office block in one corner.

About 30-50 m x 25-40 m. Outer walls 0.3 m concrete (or brick); the office block's wall toward
the hall 0.2 m brick or concrete, plasterboard (0.1 m) between offices, 0.9-1.0 m doors onto
the hall. Racks are long wooden obstacles (the materials of `rf_world.radio.materials` have no
metal): single rows (1.1 m deep) along the edge of the rack zone, back-to-back double rows
(2.1 m) inside, with 2-3 m aisles between rows and 3 m cross aisles every 8-14 m; a 3 m
perimeter aisle (4 m in front of the loading doors) runs around them. A personnel door on the
office block's side, 1-3 loading doors (3-4 m) in the opposite wall, high windows.
"""

from __future__ import annotations

import numpy as np

from rf_world.generate.common import Building, split_widths
from rf_world.generate.layout import Layout, Region, WallSpec

__all__ = ["build"]

MAX_AREA_M2 = 1900  # the racks take about a fifth: at most about 1500 free cells
RACK = "wood"


def build(rng: np.random.Generator) -> Building:
    """One warehouse drawn from `rng`."""
    w = int(rng.integers(30, 51))
    h = int(rng.integers(25, min(40, MAX_AREA_M2 // w) + 1))
    lay = Layout(width=w, height=h)
    outer = WallSpec("concrete" if rng.random() < 0.7 else "brick", 0.3)
    block_wall = WallSpec("brick" if rng.random() < 0.6 else "concrete", 0.2)
    partition = WallSpec("plasterboard", 0.1)

    def spec(a: Region, b: Region) -> WallSpec:
        return block_wall if a.open or b.open else partition

    hall = lay.add(Region("hall", "hall", open=True, window_every_m=8.0), 0, 0, w, h)
    south = rng.random() < 0.5
    west = rng.random() < 0.5
    ob_w, ob_d = int(rng.integers(9, 17)), int(rng.integers(5, 9))
    y0, y1 = (0, ob_d) if south else (h - ob_d, h)
    x = 0 if west else w - ob_w
    door_m = float(rng.choice([0.9, 1.0]))
    n_offices = 0
    for rw in split_widths(rng, ob_w, 3, 5):
        n_offices += 1
        lay.add(Region(f"office {n_offices}", "office", door_m=door_m), x, y0, x + rw, y1)
        x += rw
    block_side, dock_side = ("S", "N") if south else ("N", "S")
    door = lay.outer_door(rng, hall, 1.0, side=block_side)
    n_docks = int(rng.integers(1, 4))
    for _ in range(n_docks):
        lay.outer_door(rng, hall, float(rng.choice([3.0, 3.5, 4.0])), side=dock_side,
                       material="wood", thickness_m=0.05)
    start = lay.inside(door)
    # The rack zone: inside the perimeter aisle, clear of the office block's side.
    ylo, yhi = (ob_d + 3, h - 4) if south else (4, h - ob_d - 3)
    along_x = rng.random() < 0.5
    n_racks = _racks(rng, lay, (3, w - 3), (ylo, yhi), along_x)
    lay.connect(rng, hall)
    lay.add_windows(rng, width_m=(1.5, 2.0))
    summary = (f"warehouse {w} m x {h} m: {n_racks} wooden racks "
               f"{'east-west' if along_x else 'north-south'}, {n_offices} offices, {n_docks} "
               f"loading door{'s' if n_docks > 1 else ''}; outer walls {outer.thickness_m:g} m "
               f"{outer.material}, office walls {block_wall.thickness_m:g} m "
               f"{block_wall.material} and 0.1 m plasterboard")
    return Building(kind="warehouse", layout=lay, outer=outer, spec=spec, start=start,
                    victim_regions=frozenset(range(len(lay.regions))), summary=summary)


def _racks(rng: np.random.Generator, lay: Layout, xs: tuple[int, int], ys: tuple[int, int],
           along_x: bool) -> int:
    """Rows of racks in the zone xs x ys; each row is split by cross aisles. Returns how many.

    A single rack covers one row of squares (centre on the row's middle, 1.1 m deep), a double
    one two rows (centre on the line between them, 2.1 m): the squares beside them stay free.
    """
    along, across = (xs, ys) if along_x else (ys, xs)
    aisle = int(rng.choice([2, 3]))
    seg = int(rng.integers(8, 15))
    rows: list[tuple[int, int]] = []  # (first square across, rows of squares)
    pos, size = across[0], 1
    while pos + size <= across[1]:
        rows.append((pos, size))
        pos += size + aisle
        size = 2 if pos + 2 + aisle + 1 <= across[1] else 1
    n = 0
    for first, size in rows:
        c = first + size / 2.0
        s = along[0]
        while s < along[1]:
            e = min(s + seg, along[1])
            if e - s >= 4:
                a, b = ((float(s), c), (float(e), c)) if along_x else ((c, float(s)), (c, float(e)))
                lay.extra_walls.append((a, b, WallSpec(RACK, size + 0.1)))
                n += 1
            s = e + 3
    return n
