"""Deterministic propagation: direct path and image-method specular reflections.

The scene is a set of planar reflectors: the vertical wall panels (centre lines of the walls,
window panes included, doors are gaps) and the horizontal floor (z = 0) and ceiling
(z = `height_m`). Every sequence of up to `reflections` reflections (walls, floor and ceiling
together) whose back-traced path hits each reflector inside its bounds is a path. On every leg
each wall panel the leg crosses multiplies the path by its P.2040 slab transmission at the
leg's incidence angle; each reflection by the slab reflection at its incidence angle. Antenna
gains are applied per path at the angle of departure (transmitter) and arrival (receiver, for
each requested heading). Paths are summed in power (incoherent, the default) or in complex
amplitude (coherent).

How the paths are found: walls are vertical and span floor to ceiling, so a path is a
plan-view path (wall reflections, found by 2-D beam tracing: `rf_world.radio.beams`) combined
with a vertical bounce pattern (`rf_world.radio.vertical`). Paths that cannot reach a power
gain of `floor_gain_db` are culled per image and per patch of the plan (`rf_world.radio.tiles`),
which keeps the cost about linear in the building's size; the direct path is always traced.

Polarisation: walls see an unpolarised wave, so a path's power coefficient at each interaction
is the mean of the TE and TM powers. The coherent sum uses that magnitude with the TE phase.

The per-point work is a numba kernel (`rf_world.radio.kernel`, optionally parallel over
patches of points); the scene arrays are built once per `Propagator`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.geometry import MATERIALS, FloorPlanGeometry, Panels
from rf_world.mission import Mission, Victim
from rf_world.radio.antennas import AntennaPattern
from rf_world.radio.beams import build_tree, node_candidates
from rf_world.radio.freespace import wavelength_m
from rf_world.radio.kernel import gain_parallel, gain_serial, point_records
from rf_world.radio.materials import complex_permittivity, slab_table
from rf_world.radio.vertical import VerticalPatterns, fold_points, fold_z

__all__ = ["Path", "Propagator", "Surfaces", "Transmitter", "path_gain", "trace_paths"]

FLOOR_MATERIAL = "concrete"
FLOOR_THICKNESS_M = 0.2  # floor and ceiling slabs: 20 cm concrete
MAX_REFLECTIONS = 8
_GROUP_M = 4.0  # m: points evaluated together share one list of the images reaching them
FLOOR_GAIN_DB = -150.0  # paths bound to stay below this power gain are not traced
_PARALLEL_MIN = 512  # points; below this the thread start-up costs more than it saves



@dataclass(frozen=True)
class Surfaces:
    """The reflectors and obstacles the radio sees (plan frame, metres).

    `panels`: vertical wall slabs. `floor`/`ceiling`: whether those planes reflect (a
    `height_m` ceiling always bounds the scene). Floor and ceiling are slabs of
    `slab_material` and `slab_thickness_m` covering [0, size_x] x [0, size_y], or the whole
    plane when `size_m` is None.
    """

    panels: Panels
    size_m: tuple[float, float] | None
    height_m: float
    floor: bool = True
    ceiling: bool = True
    slab_material: str = FLOOR_MATERIAL
    slab_thickness_m: float = FLOOR_THICKNESS_M

    @classmethod
    def from_mission(cls, mission: Mission, geometry: FloorPlanGeometry | None = None
                     ) -> Surfaces:
        geo = geometry or FloorPlanGeometry(mission.floorplan)
        return cls.of_plan(geo, mission.floorplan.size_m, mission.floorplan.wall_height_m)

    @classmethod
    def of_plan(cls, geometry: FloorPlanGeometry, size_m: Sequence[float],
                height_m: float) -> Surfaces:
        """The plan's walls, floor and ceiling (`size_m` x, y extent; `height_m` ceiling)."""
        return cls(panels=geometry.panels(), size_m=(float(size_m[0]), float(size_m[1])),
                   height_m=height_m)

    @classmethod
    def of(cls, walls: list[tuple[tuple[float, float], tuple[float, float], float, str]],
           *, size_m: tuple[float, float] | None = None, height_m: float = 3.0,
           floor: bool = False, ceiling: bool = False) -> Surfaces:
        """A scene from explicit `(from, to, thickness_m, material)` walls (tests, studies)."""
        n = len(walls)
        panels = Panels(
            a=np.asarray([w[0] for w in walls], dtype=float).reshape(n, 2),
            b=np.asarray([w[1] for w in walls], dtype=float).reshape(n, 2),
            thickness_m=np.asarray([w[2] for w in walls], dtype=float).reshape(n),
            material=np.asarray([MATERIALS.index(w[3]) for w in walls], dtype=np.int64).reshape(n),
            kind=np.zeros(n, dtype=np.int64))
        return cls(panels=panels, size_m=size_m, height_m=height_m, floor=floor, ceiling=ceiling)


@dataclass(frozen=True)
class Transmitter:
    """The victim's phone: position (x, y, z) m, power dBm, carrier Hz, antenna and boresight."""

    position_m: tuple[float, float, float]
    power_dbm: float
    frequency_hz: float
    antenna: AntennaPattern = field(default_factory=lambda: AntennaPattern(directional=False))
    boresight_deg: float = 0.0

    @classmethod
    def from_mission(cls, mission: Mission) -> Transmitter:
        """The mission's (first) victim where it lies; `MissionError` when it has no position."""
        return cls.of_victim(mission.victim, mission.victim_xy())

    @classmethod
    def of_victim(cls, v: Victim, xy: tuple[float, float]) -> Transmitter:
        """A victim's phone (power, band, antenna, height) placed at plan `xy` metres."""
        return cls(position_m=(float(xy[0]), float(xy[1]), v.height_m),
                   power_dbm=v.tx_power_dbm, frequency_hz=v.frequency_hz,
                   antenna=AntennaPattern.from_mission(v.antenna),
                   boresight_deg=v.antenna.boresight_deg or 0.0)


@dataclass(frozen=True)
class Path:
    """One propagation path at one receiver point (for inspection and tests).

    `surfaces`: reflector indices in order (panel index, or `n_panels` floor, `n_panels+1`
    ceiling); `points_m` [k, 3] the reflection points; `power_gain` the linear
    |coefficients|^2 * (lambda / 4 pi L)^2 * G_tx (receiver gain excluded); angles in degrees,
    azimuth clockwise from north, zenith from up. The AoA points from the receiver toward
    where the wave comes from.
    """

    surfaces: tuple[int, ...]
    points_m: NDArray[np.float64]
    length_m: float
    power_gain: float
    phase_rad: float
    aod_az_deg: float
    aod_zen_deg: float
    aoa_az_deg: float
    aoa_zen_deg: float


class _SceneArrays:
    """The arrays of a (surfaces, transmitter, receiver antenna, order) as the kernel wants them:
    wall panels, slab tables, the plan-view image tree and the vertical bounce patterns."""

    def __init__(self, surfaces: Surfaces, tx: Transmitter, rx_antenna: AntennaPattern,
                 reflections: int, floor_gain: float) -> None:
        if not 0 <= reflections <= MAX_REFLECTIONS:
            raise ValueError(f"reflection order must be 0..{MAX_REFLECTIONS}, got {reflections}")
        p = surfaces.panels
        n = len(p)
        d = p.b - p.a
        length = np.linalg.norm(d, axis=1)
        if np.any(length <= 0):
            raise ValueError("a wall panel has zero length")
        u = d / length[:, None]
        self.n_panels = n
        self.height_m = float(surfaces.height_m)
        self.pa = np.ascontiguousarray(p.a, dtype=float).reshape(n, 2)
        self.pu = np.ascontiguousarray(u).reshape(n, 2)
        self.pn = np.ascontiguousarray(np.stack([-u[:, 1], u[:, 0]], axis=1)).reshape(n, 2)
        self.plen = np.ascontiguousarray(length).reshape(n)
        # Plane id of every panel: collinear panels share one.
        plane = np.arange(n, dtype=np.int64)
        for i in range(n):
            for j in range(i):
                if self._coplanar(i, j):
                    plane[i] = plane[j]
                    break
        self.plane = plane
        f = tx.frequency_hz
        self.k0 = 2.0 * math.pi / wavelength_m(f)
        self.wavelength = wavelength_m(f)
        # One slab table per distinct (material, thickness); the floor/ceiling slab last.
        keys = [(int(m), float(t)) for m, t in zip(p.material, p.thickness_m, strict=True)]
        slab = (MATERIALS.index(surfaces.slab_material), float(surfaces.slab_thickness_m))
        distinct = sorted(set(keys) | {slab})
        tables = [slab_table(complex_permittivity(m, f), t, self.k0) for m, t in distinct]
        self.lut = np.ascontiguousarray(np.stack(tables))
        self.mat = np.asarray([distinct.index(k) for k in keys], dtype=np.int64).reshape(n)
        self.slab_mat = distinct.index(slab)
        # The most a crossing keeps, over all angles (for the pruning bounds).
        self.t_max = np.asarray(self.lut[self.mat, :, 1].max(axis=1) if n else [], dtype=float)
        self.tx = np.asarray(tx.position_m, dtype=float)
        self.tx_ant = tx.antenna.as_array()
        self.tx_boresight = float(tx.boresight_deg)
        self.gain_max = 10.0 ** ((tx.antenna.gain_dbi + rx_antenna.gain_dbi) / 10.0)
        self.floor_gain = float(floor_gain)
        self.max_order = int(reflections)
        (self.parent, self.panel, self.order, self.img, self.win,
         self.cert) = build_tree(self.tx[:2].copy(), self.pa, self.pu, self.pn, self.plen,
                                  self.plane, self.t_max, np.ascontiguousarray(self.lut[:, :, 0]),
                                  self.mat, self.max_order, self.height_m + 1.0,
                                  self.wavelength, self.gain_max, self.floor_gain)
        self.cand_start, self.cand = node_candidates(self.parent, self.win, self.pa, self.pu,
                                                     self.pn, self.plen)
        self.vertical = VerticalPatterns.build(float(self.tx[2]), self.height_m, self.max_order,
                                               floor=surfaces.floor, ceiling=surfaces.ceiling)

    def kernel_args(self) -> tuple:
        """The scene tuple the kernels unpack (see `rf_world.radio.kernel`)."""
        v = self.vertical
        return (self.tx, self.parent, self.panel, self.order, self.img, self.win, self.cert,
                self.pa, self.pu, self.pn, self.plen, self.plane, self.mat, self.t_max,
                self.lut, self.slab_mat, v.z_img, v.bounces, v.first_sign, self.max_order,
                self.k0, self.wavelength, self.tx_ant, self.tx_boresight, self.gain_max,
                self.floor_gain, self.cand_start, self.cand, self.height_m)

    def _coplanar(self, s1: int, s2: int) -> bool:
        parallel = abs(float(self.pn[s1] @ self.pu[s2])) < 1e-12
        same_line = abs(float((self.pa[s2] - self.pa[s1]) @ self.pn[s1])) < 1e-9
        return parallel and same_line

    def panel_sequence(self, node: int) -> list[int]:
        """The wall panels of a tree node's plan-view path, in path order."""
        out = []
        while node > 0:
            out.append(int(self.panel[node]))
            node = int(self.parent[node])
        return out[::-1]


def _groups(pts: NDArray[np.float64]
            ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Points grouped by `_GROUP_M` square patches, the groups by blocks of 4 x 4 patches:
    (point order, group start offsets into it, block start offsets into the groups)."""
    if len(pts) == 0:
        return (np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64),
                np.zeros(1, dtype=np.int64))
    cell = np.floor(pts[:, :2] / _GROUP_M).astype(np.int64)
    cell -= cell.min(axis=0)
    block = cell // 4
    width = int(cell[:, 0].max()) + 1
    bwidth = int(block[:, 0].max()) + 1
    bkey = block[:, 1] * bwidth + block[:, 0]
    key = cell[:, 1] * width + cell[:, 0]
    order_idx = np.lexsort((key, bkey)).astype(np.int64)
    k_sorted, b_sorted = key[order_idx], bkey[order_idx]
    starts = np.concatenate([[0], np.flatnonzero(np.diff(k_sorted)) + 1, [len(pts)]])
    first_b = b_sorted[starts[:-1]]
    blocks = np.concatenate([[0], np.flatnonzero(np.diff(first_b)) + 1, [len(starts) - 1]])
    return order_idx, starts.astype(np.int64), blocks.astype(np.int64)


def _as_points(points_xyz: ArrayLike) -> NDArray[np.float64]:
    pts = np.ascontiguousarray(np.asarray(points_xyz, dtype=float))
    if pts.ndim == 1:
        pts = pts.reshape(1, -1)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape [N, 3], got {pts.shape}")
    return pts


def _as_headings(headings_deg: ArrayLike, n: int) -> NDArray[np.float64]:
    h = np.asarray(headings_deg, dtype=float)
    if h.ndim == 0:
        h = np.full((n, 1), float(h))
    elif h.ndim == 1:
        if h.shape[0] != n:
            raise ValueError(f"{h.shape[0]} headings for {n} points")
        h = h.reshape(n, 1)
    elif h.shape[0] == 1 and n != 1:
        h = np.broadcast_to(h, (n, h.shape[1]))
    if h.shape[0] != n:
        raise ValueError(f"headings of shape {h.shape} do not match {n} points")
    return np.ascontiguousarray(h)


class Propagator:
    """The deterministic model for one (surfaces, transmitter, receiver antenna, order).

    `reflections` is the image-method order: wall, floor and ceiling reflections together.
    Paths whose power gain is bound to stay below `floor_gain_db` (dB; -160 by default, far
    under any receiver's sensitivity) are not traced (`rf_world.radio.beams`).

    `parallel` runs large batches on numba's threads. It is off by default: the serial kernel
    already computes a whole order-2 map in a fraction of a second, and numba's OpenMP layer
    aborts a forked child (multiprocessing) that runs a parallel kernel after its parent did.
    """

    def __init__(self, surfaces: Surfaces, tx: Transmitter, rx_antenna: AntennaPattern, *,
                 reflections: int = 2,
                 combine: Literal["incoherent", "coherent"] = "incoherent",
                 parallel: bool = False, floor_gain_db: float = FLOOR_GAIN_DB) -> None:
        if combine not in ("incoherent", "coherent"):
            raise ValueError(f"combine must be 'incoherent' or 'coherent', got {combine!r}")
        self.surfaces = surfaces
        self.tx = tx
        self.rx_antenna = rx_antenna
        self.reflections = int(reflections)
        self.combine = combine
        self.parallel = parallel
        self._a = _SceneArrays(surfaces, tx, rx_antenna, self.reflections,
                               10.0 ** (floor_gain_db / 10.0))
        self._args = self._a.kernel_args()
        self._rx_ant = rx_antenna.as_array()

    @property
    def n_images(self) -> int:
        """Nodes of the plan-view image tree (the transmitter included)."""
        return int(self._a.parent.shape[0])

    def gain(self, points_xyz: ArrayLike, headings_deg: ArrayLike) -> NDArray[np.float64]:
        """Linear path gain: [N, H] for headings [N, H] or [1, H]; [N, 1] for [N] or a scalar."""
        pts = _as_points(points_xyz)
        head = np.ascontiguousarray(_as_headings(headings_deg, pts.shape[0]))
        kernel = gain_parallel if self.parallel and len(pts) >= _PARALLEL_MIN else gain_serial
        order_idx, starts, blocks = _groups(pts)
        return kernel(pts, head, order_idx, starts, blocks, self._args, self._rx_ant,
                      self.combine == "coherent")

    def rss_dbm(self, points_xyz: ArrayLike, headings_deg: ArrayLike) -> NDArray[np.float64]:
        """Deterministic received power (dBm), shape as `gain`."""
        g = self.gain(points_xyz, headings_deg)
        with np.errstate(divide="ignore"):
            return np.asarray(self.tx.power_dbm + 10.0 * np.log10(g))

    def trace(self, point_xyz: ArrayLike) -> list[Path]:
        """Every path that exists at one receiver point, with its geometry and angles."""
        rx = _as_points(point_xyz)[0]
        a = self._a
        capacity = a.parent.shape[0] * a.vertical.z_img.shape[0]
        rec, rec_pts = point_records(rx, self._args, capacity)
        return [self._path(rx, r, pts) for r, pts in zip(rec, rec_pts, strict=True)]

    def _path(self, rx: NDArray[np.float64], r: NDArray[np.float64],
              pts2: NDArray[np.float64]) -> Path:
        """One kernel record as a `Path`: wall and floor/ceiling reflections in path order."""
        a = self._a
        node, pattern = int(r[0]), int(r[1])
        walls = a.panel_sequence(node)
        k = len(walls)
        plan = pts2[:k + 2]
        seg = np.linalg.norm(np.diff(plan, axis=0), axis=1)
        at = np.concatenate([[0.0], np.cumsum(seg)])  # plan-view distance of every node
        l2 = float(at[-1])
        z_img = float(a.vertical.z_img[pattern])
        planes = a.vertical.planes[pattern]
        bounces = [d for d, _plane in fold_points(z_img, float(rx[2]), a.height_m, planes, l2)]
        if len(bounces) != len(planes):  # no plan-view extent: all bounces at the foot
            bounces = [0.0] * len(planes)
        events: list[tuple[float, int, NDArray[np.float64]]] = []
        for j, wall in enumerate(walls):
            z = z_img + (float(rx[2]) - z_img) * (at[j + 1] / l2 if l2 > 0 else 0.0)
            events.append((float(at[j + 1]), wall, np.array([*plan[j + 1], fold_z(z, a.height_m)])))
        for d, b in zip(bounces, planes, strict=True):
            j = int(np.clip(np.searchsorted(at, d, side="right") - 1, 0, k))
            frac = (d - at[j]) / seg[j] if j < len(seg) and seg[j] > 0 else 0.0
            xy = plan[j] + frac * (plan[j + 1] - plan[j]) if j < len(seg) else plan[j]
            events.append((d, a.n_panels + b, np.array([*xy, 0.0 if b == 0 else a.height_m])))
        events.sort(key=lambda e: e[0])
        points = np.asarray([e[2] for e in events], dtype=float).reshape(-1, 3)
        return Path(surfaces=tuple(e[1] for e in events), points_m=points,
                    length_m=float(r[4]), power_gain=float(r[2]), phase_rad=float(r[3]),
                    aod_az_deg=float(r[5]), aod_zen_deg=float(r[6]),
                    aoa_az_deg=float(r[7]), aoa_zen_deg=float(r[8]))


def path_gain(surfaces: Surfaces, tx: Transmitter, rx_antenna: AntennaPattern,
              points_xyz: ArrayLike, headings_deg: ArrayLike, *, reflections: int = 2,
              combine: Literal["incoherent", "coherent"] = "incoherent") -> NDArray[np.float64]:
    """Linear path gain (received/transmitted power) at points [N, 3] for headings (deg)."""
    prop = Propagator(surfaces, tx, rx_antenna, reflections=reflections, combine=combine)
    return prop.gain(points_xyz, headings_deg)


def trace_paths(surfaces: Surfaces, tx: Transmitter, point_xyz: ArrayLike, *,
                reflections: int = 2) -> list[Path]:
    """The paths reaching one point (receiver antenna excluded)."""
    prop = Propagator(surfaces, tx, AntennaPattern(directional=False), reflections=reflections)
    return prop.trace(point_xyz)
