"""Building layouts on a 1 m label grid, turned into walls, doors and windows.

A layout labels every 1 m square of the plan (square (i, j) covers x in [i, i+1], y in [j, j+1])
with the region it belongs to: a room, a corridor, a hall. Walls are derived from the
boundaries between regions, so they lie on whole metres. With the take-off point on a square's
centre and a 1 m grid spacing (`sar_common.grid`), every square is one search cell, and a wall
of at most 0.35 m leaves the drone (radius 0.3 m) free in the squares on both sides of it:
free cells are the squares, and moves between squares of one region are never blocked.

Open regions (corridors, lobbies, halls) meet without walls. Every other region gets a door
(`Layout.connect`) on a straight stretch of wall it shares with a region already reachable,
an open one when there is one. Doors are placed where the drone fits through: the gap leaves
more than its radius on both sides of some cell centre line, and it keeps clear of the walls
that meet the stretch. Windows go on the outer walls of the regions that want them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

__all__ = ["OUTSIDE", "Door", "LayoutError", "Layout", "Region", "Run", "WallSpec"]

OUTSIDE = -2  # the label beyond the outer walls
UNSET = -1
_END_MARGIN_M = 0.25  # a gap keeps this far from the ends of its stretch of wall
_PASS_CLEARANCE_M = 0.35  # the gap leaves this on both sides of a cell centre line (> radius)
_GAP_M = 0.5  # between two openings on one line


class LayoutError(ValueError):
    """A drawn layout cannot be completed (a room without a door, say): draw another."""


@dataclass(frozen=True)
class WallSpec:
    material: str
    thickness_m: float


@dataclass(frozen=True)
class Region:
    """A named part of the building; `open` regions join each other without walls."""

    name: str
    kind: str
    open: bool = False
    door_m: float = 0.9
    windows: bool = True
    window_every_m: float = 4.0


@dataclass(frozen=True)
class Run:
    """A straight stretch of unit edges on one grid line between the same two labels.

    `orient` "h": on the line y = `line`, x from `lo` to `hi`; "v": on x = `line`, y from `lo`
    to `hi`. `below` is the label on the lower side (y < line, or x < line).
    """

    orient: str
    line: int
    lo: int
    hi: int
    below: int
    above: int

    def point(self, s: float) -> tuple[float, float]:
        return (s, float(self.line)) if self.orient == "h" else (float(self.line), s)


@dataclass(frozen=True)
class Door:
    kind: str  # "door" or "window"
    center: tuple[float, float]
    width_m: float
    material: str
    thickness_m: float


@dataclass
class Layout:
    """The label grid of one building and the openings placed on it (the mutable builder)."""

    width: int
    height: int
    regions: list[Region] = field(default_factory=list)
    openings: list[Door] = field(default_factory=list)
    extra_walls: list[tuple[tuple[float, float], tuple[float, float], WallSpec]] = field(
        default_factory=list)

    def __post_init__(self) -> None:
        self.labels = np.full((self.width, self.height), UNSET, dtype=np.int64)  # [x, y]
        self._used: dict[tuple[str, int], list[tuple[float, float]]] = {}
        self.doors_between: set[frozenset[int]] = set()
        self._runs: list[Run] | None = None

    # ---- regions ---------------------------------------------------------------------
    def add(self, region: Region, x0: int, y0: int, x1: int, y1: int) -> int:
        """A new region covering squares x0 <= i < x1, y0 <= j < y1 (overwriting)."""
        self.regions.append(region)
        rid = len(self.regions) - 1
        self.paint(rid, x0, y0, x1, y1)
        return rid

    def paint(self, rid: int, x0: int, y0: int, x1: int, y1: int) -> None:
        if not (0 <= x0 < x1 <= self.width and 0 <= y0 < y1 <= self.height):
            raise LayoutError(f"rectangle {(x0, y0, x1, y1)} outside {self.width}x{self.height}")
        self.labels[x0:x1, y0:y1] = rid
        self._runs = None

    def label(self, i: int, j: int) -> int:
        if 0 <= i < self.width and 0 <= j < self.height:
            return int(self.labels[i, j])
        return OUTSIDE

    def is_open(self, rid: int) -> bool:
        return rid >= 0 and self.regions[rid].open

    def inside(self, door: Door) -> tuple[int, int]:
        """The square just inside an outer door (a cell centre line through its gap)."""
        x, y = door.center
        return (min(max(int(round(x - 0.5)), 0), self.width - 1),
                min(max(int(round(y - 0.5)), 0), self.height - 1))

    # ---- boundaries --------------------------------------------------------------------
    def runs(self) -> list[Run]:
        """Every maximal straight stretch of boundary between two different labels."""
        if self._runs is None:
            self._runs = list(self._find_runs())
        return self._runs

    def _find_runs(self) -> Iterator[Run]:
        if (self.labels == UNSET).any():
            i, j = np.argwhere(self.labels == UNSET)[0]
            raise LayoutError(f"square ({i}, {j}) belongs to no region")
        for orient, n_lines, length in (("h", self.height + 1, self.width),
                                        ("v", self.width + 1, self.height)):
            for line in range(n_lines):
                start = 0
                prev: tuple[int, int] | None = None
                for k in range(length + 1):
                    pair = self._pair(orient, line, k) if k < length else None
                    if pair != prev:
                        if prev is not None and prev[0] != prev[1]:
                            yield Run(orient, line, start, k, prev[0], prev[1])
                        start, prev = k, pair

    def _pair(self, orient: str, line: int, k: int) -> tuple[int, int]:
        if orient == "h":
            return self.label(k, line - 1), self.label(k, line)
        return self.label(line - 1, k), self.label(line, k)

    def walls(self, spec: Callable[[Region, Region], WallSpec]
              ) -> list[tuple[tuple[float, float], tuple[float, float], WallSpec]]:
        """Interior walls: runs between regions not both open, merged along a line when they
        share material and thickness; then the extra walls (racks)."""
        pieces: dict[tuple[str, int, WallSpec], list[tuple[int, int]]] = {}
        for r in self.runs():
            if OUTSIDE in (r.below, r.above) or (self.is_open(r.below) and self.is_open(r.above)):
                continue
            ws = spec(self.regions[r.below], self.regions[r.above])
            pieces.setdefault((r.orient, r.line, ws), []).append((r.lo, r.hi))
        out = []
        for (orient, line, ws), spans in sorted(pieces.items(), key=lambda kv: (
                kv[0][0], kv[0][1], min(s for s, _ in kv[1]))):
            merged: list[list[int]] = []
            for lo, hi in sorted(spans):
                if merged and merged[-1][1] == lo:
                    merged[-1][1] = hi
                else:
                    merged.append([lo, hi])
            for lo, hi in merged:
                a = (float(lo), float(line)) if orient == "h" else (float(line), float(lo))
                b = (float(hi), float(line)) if orient == "h" else (float(line), float(hi))
                out.append((a, b, ws))
        return out + list(self.extra_walls)

    def runs_between(self, a: int, b: int) -> list[Run]:
        return [r for r in self.runs() if {r.below, r.above} == {a, b}]

    # ---- openings ----------------------------------------------------------------------
    def slots(self, run: Run, width_m: float) -> list[float]:
        """Centres (along the run) where an opening of `width_m` fits and is free."""
        out = []
        for twice in range(2 * run.lo, 2 * run.hi + 1):
            c = twice / 2.0
            lo, hi = c - width_m / 2, c + width_m / 2
            if lo < run.lo + _END_MARGIN_M or hi > run.hi - _END_MARGIN_M:
                continue
            if not self._free_interval(run, lo, hi):
                continue
            out.append(c)
        return out

    def door_slots(self, run: Run, width_m: float) -> list[float]:
        """`slots` where the drone passes: some cell centre line k + 0.5 clears both jambs."""
        return [c for c in self.slots(run, width_m)
                if any(c - width_m / 2 <= k + 0.5 - _PASS_CLEARANCE_M
                       and c + width_m / 2 >= k + 0.5 + _PASS_CLEARANCE_M
                       for k in range(math.floor(c - width_m / 2), math.ceil(c + width_m / 2)))]

    def _free_interval(self, run: Run, lo: float, hi: float) -> bool:
        return all(hi + _GAP_M <= u_lo or lo - _GAP_M >= u_hi
                   for u_lo, u_hi in self._used.get((run.orient, run.line), []))

    def place(self, run: Run, center: float, width_m: float, *, kind: str, material: str,
              thickness_m: float) -> Door:
        self._used.setdefault((run.orient, run.line), []).append(
            (center - width_m / 2, center + width_m / 2))
        op = Door(kind, run.point(center), round(width_m, 3), material, thickness_m)
        self.openings.append(op)
        if kind == "door":
            self.doors_between.add(frozenset((run.below, run.above)))
        return op

    def add_door(self, rng: np.random.Generator, a: int, b: int, width_m: float, *,
                 material: str = "wood", thickness_m: float = 0.04) -> Door | None:
        """A door of `width_m` at a random free place between regions a and b, if any."""
        choices = [(r, c) for r in self.runs_between(a, b) for c in self.door_slots(r, width_m)]
        if not choices:
            return None
        run, c = choices[int(rng.integers(len(choices)))]
        return self.place(run, c, width_m, kind="door", material=material,
                          thickness_m=thickness_m)

    def connect(self, rng: np.random.Generator, start: int) -> None:
        """Give every region a door toward the part already reachable from `start`.

        Open regions reach their open neighbours freely; a closed region's door goes to an
        open neighbour when it has one, else to a reachable room. Raises `LayoutError` when
        some region cannot be reached (draw another layout).
        """
        n = len(self.regions)
        neighbours: dict[int, set[int]] = {i: set() for i in range(n)}
        for r in self.runs():
            if r.below >= 0 and r.above >= 0:
                neighbours[r.below].add(r.above)
                neighbours[r.above].add(r.below)
        reached = self._closure({start}, neighbours)
        while len(reached) < n:
            progress = False
            for rid in range(n):
                if rid in reached:
                    continue
                near = sorted(neighbours[rid] & reached)
                near_open = [k for k in near if self.is_open(k)]
                for group in (near_open, [k for k in near if not self.is_open(k)]):
                    order = [group[i] for i in rng.permutation(len(group))]
                    if any(self.add_door(rng, rid, k, self.regions[rid].door_m) for k in order):
                        reached = self._closure(reached | {rid}, neighbours)
                        progress = True
                        break
            if not progress:
                missing = sorted(set(range(n)) - reached)
                raise LayoutError(f"no door fits into {[self.regions[i].name for i in missing]}")

    def _closure(self, seed: set[int], neighbours: dict[int, set[int]]) -> set[int]:
        """Regions reachable from `seed` through open-open joins and doors placed so far."""
        out = set(seed)
        todo = list(seed)
        while todo:
            a = todo.pop()
            for b in neighbours[a]:
                if b in out:
                    continue
                if (self.is_open(a) and self.is_open(b)) or frozenset((a, b)) in self.doors_between:
                    out.add(b)
                    todo.append(b)
        return out

    def outer_door(self, rng: np.random.Generator, rid: int, width_m: float, *,
                   side: str | None = None, material: str = "wood",
                   thickness_m: float = 0.05) -> Door:
        """A door in the outer wall of region `rid` (on `side` S/E/N/W if given)."""
        choices = [(r, c) for r in self._outer_runs(rid, side)
                   for c in self.door_slots(r, width_m)]
        if not choices:
            raise LayoutError(f"no outer door of {width_m} m fits {self.regions[rid].name}")
        run, c = choices[int(rng.integers(len(choices)))]
        return self.place(run, c, width_m, kind="door", material=material,
                          thickness_m=thickness_m)

    def _outer_runs(self, rid: int, side: str | None = None) -> list[Run]:
        sides = {"S": ("h", 0), "N": ("h", self.height), "W": ("v", 0), "E": ("v", self.width)}
        out = []
        for r in self.runs():
            if {r.below, r.above} != {rid, OUTSIDE}:
                continue
            if side is None or (r.orient, r.line) == sides[side]:
                out.append(r)
        return out

    def add_windows(self, rng: np.random.Generator, *,
                    width_m: tuple[float, float] = (1.2, 2.4)) -> None:
        """Glass windows along the outer walls of every region that wants them, about one
        per `Region.window_every_m` of wall."""
        for rid, region in enumerate(self.regions):
            if not region.windows:
                continue
            for run in self._outer_runs(rid):
                length = run.hi - run.lo
                n = int(length // region.window_every_m)
                if n == 0 and length >= 3:
                    n = 1
                for k in range(n):
                    slot = length / n
                    w = min(round(float(rng.uniform(*width_m)), 1), slot - 1.4)
                    if w < 0.8:
                        continue
                    c = round(run.lo + slot * (k + 0.5), 2)
                    lo, hi = c - w / 2, c + w / 2
                    if self._free_interval(run, lo, hi) and lo >= run.lo + 0.5 \
                            and hi <= run.hi - 0.5:
                        self.place(run, c, w, kind="window", material="glass",
                                   thickness_m=0.006)
