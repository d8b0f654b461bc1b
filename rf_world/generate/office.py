"""Office buildings: a corridor with rooms on both sides, a lobby or a cross corridor.

About 30-45 m x 20-30 m. Outer walls of concrete or brick (0.25-0.35 m); the corridor walls of
brick (0.15 m) or concrete (0.2 m); partitions between rooms of plasterboard or brick (0.1 m).
One variant has an entrance lobby across the whole depth at one end, the other a cross
corridor from the entrance on the south wall; either may end in a room across the building.
Rooms are 3-7 m wide (now and then an open-plan room of 8-12 m), each with a 0.9-1.0 m door
onto a corridor, and windows on their outer walls.
"""

from __future__ import annotations

import numpy as np

from rf_world.generate.common import Building, split_widths
from rf_world.generate.layout import Layout, LayoutError, Region, WallSpec

__all__ = ["build"]


def build(rng: np.random.Generator) -> Building:
    """One office building drawn from `rng`."""
    w = int(rng.integers(30, 46))
    h = int(rng.integers(20, 31))
    lay = Layout(width=w, height=h)
    outer = WallSpec(str(rng.choice(["concrete", "brick"])), float(rng.choice([0.25, 0.3, 0.35])))
    corridor_wall = (WallSpec("brick", 0.15) if rng.random() < 0.6 else WallSpec("concrete", 0.2))
    partition = (WallSpec("plasterboard", 0.1) if rng.random() < 0.7 else WallSpec("brick", 0.1))
    cw = int(rng.choice([2, 3]))
    cy = (h - cw) // 2 + int(rng.integers(-2, 3))  # near the middle: strips about 7-15 m deep
    door_m = float(rng.choice([0.9, 1.0]))
    corridor = Region("corridor", "corridor", open=True, windows=True)

    def spec(a: Region, b: Region) -> WallSpec:
        return corridor_wall if a.open or b.open else partition

    # West to east: a lobby or end rooms across the whole depth, and between them the stretch
    # with rooms on both sides of the main corridor.
    lobby_variant = rng.random() < 0.5
    x_lo, x_hi = 0, w  # the part with rooms on both sides of the corridor
    if lobby_variant:
        lw = int(rng.integers(5, 9))
        west = rng.random() < 0.5
        lx0, lx1 = (0, lw) if west else (w - lw, w)
        lobby = lay.add(Region("lobby", "lobby", open=True), lx0, 0, lx1, h)
        x_lo, x_hi = (lw, w) if west else (0, w - lw)
        entrance_region, entrance_side = lobby, str(rng.choice(["S", "N"]))
    ends = []
    for end in ("W", "E"):
        if lobby_variant and ((end == "W") == west):
            continue
        if rng.random() < 0.4:
            ew = int(rng.integers(4, 8))
            ends.append(end)
            if end == "W":
                lay.add(Region("end room", "room", door_m=door_m), x_lo, 0, x_lo + ew, h)
                x_lo += ew
            else:
                lay.add(Region("end room", "room", door_m=door_m), x_hi - ew, 0, x_hi, h)
                x_hi -= ew
    main = lay.add(corridor, x_lo, cy, x_hi, cy + cw)
    segments = [(x_lo, x_hi)]
    full = True
    if not lobby_variant:
        cx = int(rng.integers(x_lo + 6, x_hi - 9 + 1))
        full = rng.random() < 0.5
        cross = lay.add(corridor, cx, 0, cx + 3, h if full else cy + cw)
        segments = [(x_lo, cx), (cx + 3, x_hi)]
        entrance_region, entrance_side = cross, "S"
    n_rooms = 0
    for (y0, y1), segs in (((0, cy), segments), ((cy + cw, h), segments if full
                                                else [(x_lo, x_hi)])):
        for s0, s1 in segs:
            x = s0
            for rw in split_widths(rng, s1 - s0, 3, 7, big=(8, 12), p_big=0.15):
                n_rooms += 1
                lay.add(Region(f"room {n_rooms}", "room", door_m=door_m), x, y0, x + rw, y1)
                x += rw
    door = lay.outer_door(rng, entrance_region, 1.8, side=entrance_side)
    start = lay.inside(door)
    lay.connect(rng, main)
    # Now and then a door between two neighbouring rooms (a suite).
    rooms = [i for i, r in enumerate(lay.regions) if not r.open]
    for _ in range(int(rng.integers(0, 3))):
        a = rooms[int(rng.integers(len(rooms)))]
        nbrs = sorted({r.above if r.below == a else r.below for r in lay.runs()
                       if a in (r.below, r.above)} & set(rooms) - {a})
        if nbrs:
            lay.add_door(rng, a, nbrs[int(rng.integers(len(nbrs)))], door_m)
    lay.add_windows(rng)
    if not rooms:
        raise LayoutError("an office without rooms")
    what = "a lobby" if lobby_variant else "a cross corridor"
    summary = (f"office {w} m x {h} m: {n_rooms + len(ends)} rooms off a {cw} m corridor and "
               f"{what}; outer walls {outer.thickness_m:g} m {outer.material}, corridor walls "
               f"{corridor_wall.thickness_m:g} m {corridor_wall.material}, partitions "
               f"{partition.thickness_m:g} m {partition.material}")
    return Building(kind="office", layout=lay, outer=outer, spec=spec, start=start,
                    victim_regions=frozenset(rooms), summary=summary)

