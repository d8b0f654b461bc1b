"""Floor-plan geometry and the one wall rule.

Walls are rectangles (a centre-line segment with a thickness). Doors cut a gap into the wall
they lie on; windows replace that stretch of wall with a glass pane that blocks flight but lets
radio through with the glass's loss. `FloorPlanGeometry.travel` is the wall rule: how far a
disk of radius `r` can move in a straight line from A toward B before it would touch any wall.
The fake autopilot and the training environment both call it (docs/DESIGN.md section 1).

Exactness: the set of disk centres that touch a rectangle is the rectangle grown by `r`, whose
boundary lies inside the union of the capsules of radius `r` around the rectangle's four edges.
A centre moving from outside can only enter the grown rectangle through that boundary, so the
first entry into any edge capsule is the exact stopping distance (no rounding of wall corners).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.floorplan import Floorplan, Opening

__all__ = ["FloorPlanGeometry", "MATERIALS", "Panels", "find_host_wall"]

# Index order of materials in `Panels.material`; rf_world.radio keys its tables on these names.
MATERIALS: tuple[str, ...] = ("concrete", "brick", "plasterboard", "wood", "glass")

_EPS = 1e-9


@dataclass(frozen=True)
class Panels:
    """Thin vertical slabs the radio sees, as parallel arrays (one row per panel).

    `a`, `b`: centre-line end points [n, 2] in metres; `thickness_m` [n]; `material` [n] index
    into `MATERIALS`; `kind` [n]: 0 wall, 1 outer wall, 2 window pane. Doors are gaps: no panel.
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    thickness_m: NDArray[np.float64]
    material: NDArray[np.int64]
    kind: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.a.shape[0])


@dataclass(frozen=True)
class _Piece:
    a: tuple[float, float]
    b: tuple[float, float]
    thickness_m: float
    material: str
    kind: int
    blocks_flight: bool
    flight_thickness_m: float


_Host = tuple[tuple[float, float], tuple[float, float], float, str, int]


def _host_walls(floorplan: Floorplan) -> list[_Host]:
    """Outer walls (centred on the plan edges, extended to close the corners), then the rest."""
    w, h = floorplan.size_m
    t = floorplan.outer_walls.thickness_m
    mat = floorplan.outer_walls.material
    half = t / 2
    hosts: list[_Host] = [
        ((-half, 0.0), (w + half, 0.0), t, mat, 1),
        ((w, -half), (w, h + half), t, mat, 1),
        ((w + half, h), (-half, h), t, mat, 1),
        ((0.0, h + half), (0.0, -half), t, mat, 1),
    ]
    hosts += [(wl.start, wl.end, wl.thickness_m, wl.material, 0) for wl in floorplan.walls]
    return hosts


def find_host_wall(floorplan: Floorplan, opening: Opening) -> int | None:
    """Index of the wall an opening lies on (its centre within the wall's thickness and the
    whole width inside the wall's length), outer walls first; None if there is none."""
    c = np.asarray(opening.center, dtype=float)
    for i, (a, b, t, _m, _k) in enumerate(_host_walls(floorplan)):
        pa, pb = np.asarray(a, float), np.asarray(b, float)
        length = float(np.linalg.norm(pb - pa))
        u = (pb - pa) / length
        s = float((c - pa) @ u)
        off = abs(float((c - pa) @ np.array([-u[1], u[0]])))
        if off <= t / 2 + 1e-6 and opening.width_m / 2 <= s <= length - opening.width_m / 2:
            return i
    return None


class FloorPlanGeometry:
    """Walls, openings and the wall rule of one floor plan (plan frame, metres)."""

    def __init__(self, floorplan: Floorplan) -> None:
        self.floorplan = floorplan
        self._host = _host_walls(floorplan)
        self.pieces = self._cut_openings(floorplan.openings)
        self._build_flight_edges()

    # ---- construction -------------------------------------------------------------------
    def host_wall(self, opening: Opening) -> int | None:
        """Index of the wall (outer walls first, then `floorplan.walls`) the opening lies on."""
        return find_host_wall(self.floorplan, opening)

    def _cut_openings(self, openings: tuple[Opening, ...]) -> list[_Piece]:
        cuts: dict[int, list[tuple[float, float, Opening]]] = {}
        for op in openings:
            i = self.host_wall(op)
            if i is None:  # validated by the mission loader; defensive for direct use
                raise ValueError(f"opening at {op.center} is not on any wall")
            ha, hb = (np.asarray(p, float) for p in self._host[i][:2])
            s = float((np.asarray(op.center) - ha) @ ((hb - ha) / np.linalg.norm(hb - ha)))
            cuts.setdefault(i, []).append((s - op.width_m / 2, s + op.width_m / 2, op))
        pieces: list[_Piece] = []
        for i, (a, b, t, mat, kind) in enumerate(self._host):
            pa, pb = np.asarray(a, float), np.asarray(b, float)
            length = float(np.linalg.norm(pb - pa))
            u = (pb - pa) / length

            def at(s: float, pa: NDArray[np.float64] = pa, u: NDArray[np.float64] = u
                   ) -> tuple[float, float]:
                p = pa + s * u
                return (float(p[0]), float(p[1]))

            pos = 0.0
            for lo, hi, op in sorted(cuts.get(i, []), key=lambda c: c[0]):
                if lo > pos + _EPS:
                    pieces.append(_Piece(at(pos), at(lo), t, mat, kind, True, t))
                if op.kind == "window":
                    pieces.append(_Piece(at(lo), at(hi), op.pane_thickness_m, op.pane_material,
                                         2, True, t))
                pos = max(pos, hi)
            if length > pos + _EPS:
                pieces.append(_Piece(at(pos), at(length), t, mat, kind, True, t))
        return pieces

    def _build_flight_edges(self) -> None:
        rects = [p for p in self.pieces if p.blocks_flight]
        edges = []
        corners = []
        for p in rects:
            a, b = np.asarray(p.a, float), np.asarray(p.b, float)
            u = (b - a) / np.linalg.norm(b - a)
            n = np.array([-u[1], u[0]]) * p.flight_thickness_m / 2
            c = [a + n, b + n, b - n, a - n]
            corners.append(c)
            for k in range(4):
                edges.append((c[k], c[(k + 1) % 4]))
        self._rect_corners = np.asarray(corners, dtype=float).reshape(-1, 4, 2)
        self._ea = np.asarray([e[0] for e in edges], dtype=float).reshape(-1, 2)
        self._eb = np.asarray([e[1] for e in edges], dtype=float).reshape(-1, 2)

    # ---- what the radio sees ------------------------------------------------------------
    def panels(self) -> Panels:
        """Every slab the radio model sees (walls cut around doors, window panes)."""
        return Panels(
            a=np.asarray([p.a for p in self.pieces], dtype=float).reshape(-1, 2),
            b=np.asarray([p.b for p in self.pieces], dtype=float).reshape(-1, 2),
            thickness_m=np.asarray([p.thickness_m for p in self.pieces], dtype=float),
            material=np.asarray([MATERIALS.index(p.material) for p in self.pieces], dtype=np.int64),
            kind=np.asarray([p.kind for p in self.pieces], dtype=np.int64),
        )

    @property
    def wall_rectangles(self) -> NDArray[np.float64]:
        """Corners [n, 4, 2] of every rectangle that blocks flight (walls and windows)."""
        return self._rect_corners

    # ---- the wall rule ------------------------------------------------------------------
    def inside_wall(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True where a point lies inside (or on) a flight-blocking rectangle."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        c = self._rect_corners
        o = c[:, 0]
        e1, e2 = c[:, 1] - o, c[:, 3] - o
        d = p[:, None, :] - o[None]
        s1 = np.einsum("mnk,nk->mn", d, e1) / np.einsum("nk,nk->n", e1, e1)
        s2 = np.einsum("mnk,nk->mn", d, e2) / np.einsum("nk,nk->n", e2, e2)
        return np.any((s1 >= 0) & (s1 <= 1) & (s2 >= 0) & (s2 <= 1), axis=1)

    def clearance_many(self, points: ArrayLike) -> NDArray[np.float64]:
        """Distance (m) from each point to the nearest wall surface; 0 inside a wall."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        d = np.full(len(p), np.inf)
        # In blocks of nearby points, against the edges that can be nearest to some point of
        # the block: the cost grows with the plan's size, not with its square. Exact: an edge
        # farther from the block's box than every point's nearest edge so far cannot be nearer.
        order = np.lexsort((p[:, 0], np.floor(p[:, 1] / 8.0)))
        lo_e = np.minimum(self._ea, self._eb)
        hi_e = np.maximum(self._ea, self._eb)
        for block in np.array_split(order, max(1, len(order) // 256)):
            if not len(block) or not len(self._ea):
                continue
            pb = p[block]
            gap = np.maximum(0.0, np.maximum(lo_e - pb.max(axis=0), pb.min(axis=0) - hi_e))
            box_dist = np.hypot(gap[:, 0], gap[:, 1])
            reach = max(float(np.partition(box_dist, min(7, len(box_dist) - 1))[
                min(7, len(box_dist) - 1)]), 1.0)
            while True:
                near = box_dist <= reach
                db = self._edge_distance(pb, self._ea[near], self._eb[near])
                if np.all(db <= reach) or near.all():
                    break
                reach = float(db.max())
            d[block] = db
        return np.where(self.inside_wall(p), 0.0, d)

    @staticmethod
    def _edge_distance(p: NDArray[np.float64], ea: NDArray[np.float64], eb: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
        """Distance (m) from each point [M, 2] to the nearest of the edges (ea, eb) [E, 2]."""
        if not len(ea):
            return np.full(len(p), np.inf)
        a, b = ea[None], eb[None]
        ab = b - a
        t = np.clip(np.einsum("mnk,mnk->mn", p[:, None] - a, ab) / np.einsum("mnk,mnk->mn", ab, ab),
                    0.0, 1.0)
        q = a + t[..., None] * ab
        return np.asarray(np.min(np.linalg.norm(p[:, None] - q, axis=2), axis=1))

    def clearance(self, point: ArrayLike) -> float:
        return float(self.clearance_many(point)[0])

    def travel_many(self, start: ArrayLike, end: ArrayLike, radius_m: float) -> NDArray[np.float64]:
        """The wall rule, vectorised over moves.

        For each move from `start[i]` toward `end[i]`, the distance (m) the centre of a disk of
        radius `radius_m` can travel before the disk touches a wall; the full length if nothing
        is in the way. A disk already touching a wall may move away from it but not into it.
        """
        a = np.asarray(start, dtype=float).reshape(-1, 2)
        b = np.asarray(end, dtype=float).reshape(-1, 2)
        delta = b - a
        length = np.linalg.norm(delta, axis=1)
        safe = np.where(length > 0, length, 1.0)
        d = delta / safe[:, None]
        r = float(radius_m)
        c, e = self._ea[None], self._eb[None]  # [1, E, 2]
        ce = e - c
        seg_len = np.linalg.norm(ce, axis=2)
        u = ce / seg_len[..., None]
        n = np.stack([-u[..., 1], u[..., 0]], axis=2)
        ac = a[:, None, :] - c  # [M, E, 2]
        dd = d[:, None, :]
        s0 = np.einsum("mek,mek->me", ac, np.broadcast_to(n, ac.shape))
        dn = np.einsum("mek,mek->me", np.broadcast_to(dd, ac.shape), np.broadcast_to(n, ac.shape))
        u0 = np.einsum("mek,mek->me", ac, np.broadcast_to(u, ac.shape))
        du = np.einsum("mek,mek->me", np.broadcast_to(dd, ac.shape), np.broadcast_to(u, ac.shape))
        inf = np.inf
        best = np.full(s0.shape, inf)
        # (1) the two side lines of the capsule
        with np.errstate(divide="ignore", invalid="ignore"):
            t_side = (np.sign(s0) * r - s0) / dn
            ok = (np.abs(s0) > r) & (s0 * dn < 0) & np.isfinite(t_side)
            u_hit = u0 + np.where(ok, t_side, 0.0) * du
        ok &= (u_hit >= 0) & (u_hit <= seg_len)
        best = np.where(ok, np.minimum(best, t_side), best)
        # (2) the circles at both ends
        for pt in (c, e):
            ap = a[:, None, :] - pt
            bq = np.einsum("mek,mek->me", ap, np.broadcast_to(dd, ap.shape))
            cq = np.einsum("mek,mek->me", ap, ap) - r * r
            disc = bq * bq - cq
            t_c = -bq - np.sqrt(np.maximum(disc, 0.0))
            ok = (disc >= 0) & (cq > 0) & (t_c >= 0)
            best = np.where(ok, np.minimum(best, t_c), best)
        # (3) already within r of an edge: blocked at once if moving toward it
        tq = np.clip(u0 / seg_len, 0.0, 1.0)
        q = c + tq[..., None] * ce
        aq = a[:, None, :] - q
        dist = np.linalg.norm(aq, axis=2)
        toward = np.einsum("mek,mek->me", aq, np.broadcast_to(dd, aq.shape)) < 0
        best = np.where((dist <= r) & toward, 0.0, best)
        first = np.min(best, axis=1) if best.shape[1] else np.full(a.shape[0], inf)
        first = np.maximum(first, 0.0)
        out = np.minimum(first, length)
        start_inside = self.inside_wall(a)
        return np.where(start_inside, 0.0, np.where(length > 0, out, 0.0))

    def travel(self, start: ArrayLike, end: ArrayLike, radius_m: float) -> float:
        """How far (m) a disk of `radius_m` can fly from `start` toward `end` (the wall rule)."""
        return float(self.travel_many(start, end, radius_m)[0])

    def stop_point(self, start: ArrayLike, end: ArrayLike, radius_m: float,
                   margin_m: float = 1e-3) -> tuple[tuple[float, float], bool]:
        """Where a straight flight from `start` toward `end` ends, and whether a wall stopped it.

        A blocked flight stops `margin_m` short of the contact point, so the stopped disk keeps
        strictly more than `radius_m` of clearance.
        """
        a = np.asarray(start, dtype=float)
        b = np.asarray(end, dtype=float)
        length = float(np.linalg.norm(b - a))
        go = self.travel(a, b, radius_m)
        if go >= length - _EPS:
            return (float(b[0]), float(b[1])), False
        go = max(0.0, go - margin_m)
        p = a + (b - a) / length * go if length > 0 else a
        return (float(p[0]), float(p[1])), True

    def segment_clear(self, start: ArrayLike, end: ArrayLike, radius_m: float) -> bool:
        length = math.dist(tuple(np.asarray(start, float)), tuple(np.asarray(end, float)))
        return self.travel(start, end, radius_m) >= length - _EPS
