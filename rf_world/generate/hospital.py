"""Hospital wings: wards off two long corridors around a core of treatment and service rooms.

About 40-60 m x 25-35 m (at most 1500 m2). From south to north: a row of wards, the main
corridor (3 m), the core (treatment rooms, stores, imaging: 5-11 m deep), a second corridor
(2-3 m) and the north row of wards. Links at both ends (and sometimes in the middle) join the
corridors into a ring. The entrance hall breaks the south row and opens onto the main corridor
through a 1.8 m double door in the south wall.

Outer walls of concrete (or brick), 0.3-0.35 m; corridor walls 0.2 m concrete or brick; wards
parted by 0.15 m brick or concrete; the core's walls 0.2 m concrete (imaging and theatres
are shielded). Wards are 4-6 m wide, with 1.2-1.4 m doors for beds and windows outside; core
rooms have 1.0 m doors and no windows.
"""

from __future__ import annotations

import numpy as np

from rf_world.generate.common import Building, split_widths
from rf_world.generate.layout import Layout, Region, WallSpec

__all__ = ["build"]

MAX_AREA_M2 = 1500


def build(rng: np.random.Generator) -> Building:
    """One hospital wing drawn from `rng`."""
    w = int(rng.integers(40, 61))
    h = int(rng.integers(25, min(35, MAX_AREA_M2 // w) + 1))
    lay = Layout(width=w, height=h)
    outer = WallSpec("concrete" if rng.random() < 0.8 else "brick", float(rng.choice([0.3, 0.35])))
    corridor_wall = WallSpec("concrete" if rng.random() < 0.6 else "brick", 0.2)
    ward_wall = WallSpec("brick" if rng.random() < 0.6 else "concrete", 0.15)
    core_wall = WallSpec("concrete", 0.2)
    ward_door = float(rng.choice([1.2, 1.3, 1.4]))

    def spec(a: Region, b: Region) -> WallSpec:
        if a.open or b.open:
            return corridor_wall
        if "core" in (a.kind, b.kind):
            return core_wall
        return ward_wall

    cb = int(rng.choice([2, 3]))
    ds, dn = int(rng.integers(6, 9)), int(rng.integers(6, 9))
    dc = h - 3 - cb - ds - dn
    while dc > 10 and (ds < 9 or dn < 9):  # deep building: deeper wards first
        if ds <= dn:
            ds += 1
        else:
            dn += 1
        dc -= 1
    while dc < 5:
        if ds >= dn:
            ds -= 1
        else:
            dn -= 1
        dc += 1
    ya, yc, yb, yn = ds, ds + 3, ds + 3 + dc, ds + 3 + dc + cb
    corridor = Region("corridor", "corridor", open=True)
    main = lay.add(corridor, 0, ya, w, yc)
    lay.add(corridor, 0, yb, w, yn)
    # The core between the corridors, with links at both ends and maybe one in the middle.
    links = [0, w - 3]
    if w >= 48 and rng.random() < 0.6:
        links.append(int(rng.integers(w // 3, 2 * w // 3)))
    links.sort()
    for x in links:
        lay.add(corridor, x, yc, x + 3, yb)
    n_core = 0
    for x0, x1 in zip([x + 3 for x in links[:-1]], links[1:], strict=True):
        x = x0
        for rw in split_widths(rng, x1 - x0, 3, 9):
            n_core += 1
            lay.add(Region(f"core {n_core}", "core", door_m=1.0, windows=False), x, yc, x + rw, yb)
            x += rw
    # The entrance hall in the south row, then the wards.
    ew = int(rng.integers(6, 10))
    ex = int(rng.integers(4, w - ew - 4 + 1))
    hall = lay.add(Region("entrance hall", "hall", open=True), ex, 0, ex + ew, ya)
    n_wards = 0
    for y0, y1, spans in ((0, ya, [(0, ex), (ex + ew, w)]), (yn, h, [(0, w)])):
        for s0, s1 in spans:
            x = s0
            for rw in split_widths(rng, s1 - s0, 4, 6):
                n_wards += 1
                lay.add(Region(f"ward {n_wards}", "ward", door_m=ward_door), x, y0, x + rw, y1)
                x += rw
    door = lay.outer_door(rng, hall, 1.8, side="S")
    start = lay.inside(door)
    lay.connect(rng, main)
    lay.add_windows(rng, width_m=(1.2, 2.0))
    rooms = frozenset(i for i, r in enumerate(lay.regions) if not r.open)
    summary = (f"hospital wing {w} m x {h} m: {n_wards} wards and {n_core} core rooms around two "
               f"corridors joined by {len(links)} links; outer walls {outer.thickness_m:g} m "
               f"{outer.material}, corridor walls {corridor_wall.thickness_m:g} m "
               f"{corridor_wall.material}, ward walls {ward_wall.thickness_m:g} m "
               f"{ward_wall.material}, core walls 0.2 m concrete; ward doors {ward_door:g} m")
    return Building(kind="hospital", layout=lay, outer=outer, spec=spec, start=start,
                    victim_regions=rooms, summary=summary)
