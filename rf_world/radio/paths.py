"""Deterministic propagation: direct path and image-method specular reflections.

The scene is a set of planar reflectors: the vertical wall panels (centre lines of the walls,
window panes included, doors are gaps) and the horizontal floor (z = 0) and ceiling
(z = `height_m`). For every sequence of up to `reflections` distinct reflectors the
transmitter is mirrored successively (the image method); a path exists for a receiver point
when back-tracing from the receiver toward the last image hits each reflector inside its
bounds, in order. On every leg of every path each wall panel the leg crosses multiplies the
path by its P.2040 slab transmission at the leg's incidence angle; each reflection by the slab
reflection at its incidence angle. Antenna gains are applied per path at the angle of departure
(transmitter) and arrival (receiver, for each requested heading). Paths are summed in power
(incoherent, the default) or in complex amplitude (coherent).

Polarisation: walls see an unpolarised wave, so a path's power coefficient at each interaction
is the mean of the TE and TM powers. The coherent sum uses that magnitude with the TE phase.

The per-point work is a numba kernel (`rf_world.radio.kernel`, optionally parallel over
points); the scene arrays are built once per `Propagator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.geometry import MATERIALS, FloorPlanGeometry, Panels
from rf_world.mission import Mission
from rf_world.radio.antennas import AntennaPattern
from rf_world.radio.freespace import wavelength_m
from rf_world.radio.kernel import gain_parallel, gain_serial, point_paths
from rf_world.radio.materials import complex_permittivity

__all__ = ["Path", "Propagator", "Surfaces", "Transmitter", "path_gain", "trace_paths"]

FLOOR_MATERIAL = "concrete"
FLOOR_THICKNESS_M = 0.2  # floor and ceiling slabs: 20 cm concrete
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
        return cls(panels=geo.panels(), size_m=tuple(mission.floorplan.size_m),  # type: ignore[arg-type]
                   height_m=mission.floorplan.wall_height_m)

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
        v = mission.victim
        return cls(position_m=(v.position[0], v.position[1], v.height_m),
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
    """Flat arrays of a (surfaces, transmitter, order) triple, as the kernel wants them."""

    def __init__(self, surfaces: Surfaces, tx: Transmitter, reflections: int) -> None:
        if not 0 <= reflections <= 2:
            raise ValueError(f"reflection order must be 0, 1 or 2, got {reflections}")
        p = surfaces.panels
        n = len(p)
        d = p.b - p.a
        length = np.linalg.norm(d, axis=1)
        if np.any(length <= 0):
            raise ValueError("a wall panel has zero length")
        u = d / length[:, None]
        self.n_panels = n
        self.pa = np.ascontiguousarray(p.a, dtype=float).reshape(n, 2)
        self.pu = np.ascontiguousarray(u).reshape(n, 2)
        self.pn = np.ascontiguousarray(np.stack([-u[:, 1], u[:, 0]], axis=1)).reshape(n, 2)
        self.plen = np.ascontiguousarray(length).reshape(n)
        f = tx.frequency_hz
        eta = [complex_permittivity(int(m), f) for m in p.material]
        eta += [complex_permittivity(surfaces.slab_material, f)] * 2
        self.eta = np.asarray(eta, dtype=np.complex128)
        self.thick = np.concatenate([p.thickness_m, [surfaces.slab_thickness_m] * 2]).astype(float)
        # Floor/ceiling extent (x_max, y_max; from 0) and the ceiling height.
        w, h = surfaces.size_m if surfaces.size_m is not None else (math.inf, math.inf)
        x_min = 0.0 if surfaces.size_m is not None else -math.inf
        self.bounds = np.array([w, h, surfaces.height_m, x_min])
        self.k0 = 2.0 * math.pi / wavelength_m(f)
        self.wavelength = wavelength_m(f)
        self.tx = np.asarray(tx.position_m, dtype=float)
        self.tx_ant = tx.antenna.as_array()
        self.tx_boresight = float(tx.boresight_deg)
        reflectors = list(range(n))
        if surfaces.floor:
            reflectors.append(n)
        if surfaces.ceiling:
            reflectors.append(n + 1)
        seqs: list[tuple[int, ...]] = [()]
        if reflections >= 1:
            seqs += [(s,) for s in reflectors]
        if reflections >= 2:
            seqs += [(s1, s2) for s1 in reflectors for s2 in reflectors
                     if s1 != s2 and not self._coplanar(s1, s2)]
        self.sequences = seqs
        # Plane id of every reflector: collinear panels share one; floor n, ceiling n + 1.
        plane = np.arange(n + 2, dtype=np.int64)
        for i in range(n):
            for j in range(i):
                if self._coplanar(i, j):
                    plane[i] = plane[j]
                    break
        self.plane = plane
        s_count = len(seqs)
        self.seq = np.full((s_count, 2), -1, dtype=np.int64)
        self.order = np.zeros(s_count, dtype=np.int64)
        self.img = np.zeros((s_count, 2, 3))
        for k, sq in enumerate(seqs):
            self.order[k] = len(sq)
            img = self.tx.copy()
            for j, s in enumerate(sq):
                self.seq[k, j] = s
                img = self._mirror(img, s)
                self.img[k, j] = img

    def _mirror(self, p: NDArray[np.float64], s: int) -> NDArray[np.float64]:
        q = p.copy()
        n = self.n_panels
        if s < n:
            dist = float((p[:2] - self.pa[s]) @ self.pn[s])
            q[:2] = p[:2] - 2.0 * dist * self.pn[s]
        elif s == n:
            q[2] = -p[2]
        else:
            q[2] = 2.0 * self.bounds[2] - p[2]
        return q

    def _coplanar(self, s1: int, s2: int) -> bool:
        n = self.n_panels
        if s1 >= n or s2 >= n:
            return False
        parallel = abs(float(self.pn[s1] @ self.pu[s2])) < 1e-12
        same_line = abs(float((self.pa[s2] - self.pa[s1]) @ self.pn[s1])) < 1e-9
        return parallel and same_line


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

    `parallel` runs large batches on numba's threads. It is off by default: the serial kernel
    already computes a whole order-2 map in a fraction of a second, and numba's OpenMP layer
    aborts a forked child (multiprocessing) that runs a parallel kernel after its parent did.
    """

    def __init__(self, surfaces: Surfaces, tx: Transmitter, rx_antenna: AntennaPattern, *,
                 reflections: int = 2,
                 combine: Literal["incoherent", "coherent"] = "incoherent",
                 parallel: bool = False) -> None:
        if combine not in ("incoherent", "coherent"):
            raise ValueError(f"combine must be 'incoherent' or 'coherent', got {combine!r}")
        self.surfaces = surfaces
        self.tx = tx
        self.rx_antenna = rx_antenna
        self.reflections = int(reflections)
        self.combine = combine
        self.parallel = parallel
        self._a = _SceneArrays(surfaces, tx, self.reflections)
        self._rx_ant = rx_antenna.as_array()

    def gain(self, points_xyz: ArrayLike, headings_deg: ArrayLike) -> NDArray[np.float64]:
        """Linear path gain: [N, H] for headings [N, H] or [1, H]; [N, 1] for [N] or a scalar."""
        pts = _as_points(points_xyz)
        head = _as_headings(headings_deg, pts.shape[0])
        a = self._a
        kernel = gain_parallel if self.parallel and len(pts) >= _PARALLEL_MIN else gain_serial
        return kernel(pts, head, a.tx, a.seq, a.order, a.img, a.plane, a.pa, a.pu, a.pn, a.plen,
                            a.eta, a.thick, a.bounds, a.k0, a.wavelength, a.tx_ant,
                            a.tx_boresight, self._rx_ant, self.combine == "coherent")

    def rss_dbm(self, points_xyz: ArrayLike, headings_deg: ArrayLike) -> NDArray[np.float64]:
        """Deterministic received power (dBm), shape as `gain`."""
        g = self.gain(points_xyz, headings_deg)
        with np.errstate(divide="ignore"):
            return np.asarray(self.tx.power_dbm + 10.0 * np.log10(g))

    def trace(self, point_xyz: ArrayLike) -> list[Path]:
        """Every path that exists at one receiver point, with its geometry and angles."""
        rx = _as_points(point_xyz)[0]
        a = self._a
        n_seq = a.seq.shape[0]
        out = np.zeros((n_seq, 8))
        pts = np.zeros((n_seq, 2, 3))
        point_paths(rx, a.tx, a.seq, a.order, a.img, a.plane, a.pa, a.pu, a.pn, a.plen, a.eta,
                    a.thick, a.bounds, a.k0, a.wavelength, a.tx_ant, a.tx_boresight, out, pts)
        paths = []
        for s in np.flatnonzero(out[:, 0]):
            k = int(a.order[s])
            paths.append(Path(surfaces=a.sequences[s], points_m=pts[s, :k].copy(),
                              length_m=float(out[s, 3]), power_gain=float(out[s, 1]),
                              phase_rad=float(out[s, 2]),
                              aod_az_deg=float(out[s, 4]), aod_zen_deg=float(out[s, 5]),
                              aoa_az_deg=float(out[s, 6]), aoa_zen_deg=float(out[s, 7])))
        return paths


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
