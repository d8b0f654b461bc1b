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

The per-point work is a numba kernel (optionally parallel over points); the scene arrays are
built once per `Propagator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.geometry import MATERIALS, FloorPlanGeometry, Panels
from rf_world.mission import Mission
from rf_world.radio.antennas import AntennaPattern, _element_gain_db
from rf_world.radio.freespace import wavelength_m
from rf_world.radio.materials import _slab, complex_permittivity

__all__ = ["Path", "Propagator", "Surfaces", "Transmitter", "path_gain", "trace_paths"]

FLOOR_MATERIAL = "concrete"
FLOOR_THICKNESS_M = 0.2  # floor and ceiling slabs: 20 cm concrete
_EPS = 1e-9
_END_TOL = 1e-7  # m: wall ends are closed this much beyond their end points
_PARALLEL_MIN = 512  # points; below this the thread start-up costs more than it saves

_slab_nb = numba.njit(cache=True, inline="always", error_model="numpy")(_slab)
_gain_db_nb = numba.njit(cache=True, inline="always", error_model="numpy")(_element_gain_db)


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


@numba.njit(cache=True, inline="always", error_model="numpy")
def _plane(s: int, n: int, x: float, y: float, z: float, pa: NDArray[np.float64],
           pn: NDArray[np.float64], height: float) -> float:
    """Signed distance (m) of a point to reflector `s`'s plane."""
    if s < n:
        return (x - pa[s, 0]) * pn[s, 0] + (y - pa[s, 1]) * pn[s, 1]
    if s == n:
        return z
    return z - height


@numba.njit(cache=True, error_model="numpy")
def _point_paths(rx: NDArray[np.float64], tx: NDArray[np.float64], seq: NDArray[np.int64],
                 order: NDArray[np.int64], img: NDArray[np.float64], plane: NDArray[np.int64],
                 pa: NDArray[np.float64],
                 pu: NDArray[np.float64], pn: NDArray[np.float64], plen: NDArray[np.float64],
                 eta: NDArray[np.complex128], thick: NDArray[np.float64],
                 bounds: NDArray[np.float64], k0: float, wavelength: float,
                 tx_ant: NDArray[np.float64], tx_boresight: float,
                 out: NDArray[np.float64], pts: NDArray[np.float64]) -> None:
    """Fill `out[s]` = (valid, power_gain, phase, length, aod_az, aod_zen, aoa_az, aoa_zen)
    and `pts[s]` the reflection points, for every sequence `s`, at receiver point `rx`."""
    n = pa.shape[0]
    height = bounds[2]
    nodes = np.empty((4, 3))
    cross = np.empty((max(n, 1), 3))  # per leg: (t along the leg, power factor, phase)
    for s in range(seq.shape[0]):
        k = order[s]
        out[s, 0] = 0.0
        # Back-trace reflection points from the receiver toward the images.
        nodes[k + 1, 0] = rx[0]
        nodes[k + 1, 1] = rx[1]
        nodes[k + 1, 2] = rx[2]
        nodes[0, 0] = tx[0]
        nodes[0, 1] = tx[1]
        nodes[0, 2] = tx[2]
        ok = True
        for j in range(k - 1, -1, -1):
            r = seq[s, j]
            px, py, pz = nodes[j + 2, 0], nodes[j + 2, 1], nodes[j + 2, 2]
            qx, qy, qz = img[s, j, 0], img[s, j, 1], img[s, j, 2]
            fp = _plane(r, n, px, py, pz, pa, pn, height)
            fq = _plane(r, n, qx, qy, qz, pa, pn, height)
            if not ((fp > _EPS and fq < -_EPS) or (fp < -_EPS and fq > _EPS)):
                ok = False
                break
            t = fp / (fp - fq)
            xx = px + t * (qx - px)
            yy = py + t * (qy - py)
            zz = pz + t * (qz - pz)
            if r < n:
                uu = (xx - pa[r, 0]) * pu[r, 0] + (yy - pa[r, 1]) * pu[r, 1]
                if uu < 0.0 or uu > plen[r] or zz < 0.0 or zz > height:
                    ok = False
                    break
            elif xx < bounds[3] or xx > bounds[0] or yy < bounds[3] or yy > bounds[1]:
                ok = False
                break
            nodes[j + 1, 0] = xx
            nodes[j + 1, 1] = yy
            nodes[j + 1, 2] = zz
        if not ok:
            continue
        power = 1.0
        phase = 0.0
        length = 0.0
        for leg in range(k + 1):
            px, py, pz = nodes[leg, 0], nodes[leg, 1], nodes[leg, 2]
            dx = nodes[leg + 1, 0] - px
            dy = nodes[leg + 1, 1] - py
            dz = nodes[leg + 1, 2] - pz
            dl = math.sqrt(dx * dx + dy * dy + dz * dz)
            length += dl
            if dl <= 0.0:
                continue
            # Walls crossed by this leg. The planes reflecting at its two ends are skipped; any
            # other wall whose plane a node lies on counts as crossed once, by the leg ending
            # there (a floor reflection point on a wall's centre line is inside that wall).
            # Wall ends are closed by a small tolerance so that no ray slips through the point
            # where walls meet, and walls crossed at one and the same point (a corner, a T
            # junction) count once, with the strongest loss.
            ex0 = plane[seq[s, leg - 1]] if leg > 0 else -1
            ex1 = plane[seq[s, leg]] if leg < k else -1
            n_cross = 0
            for w in range(n):
                if plane[w] == ex0 or plane[w] == ex1:
                    continue
                fp = (px - pa[w, 0]) * pn[w, 0] + (py - pa[w, 1]) * pn[w, 1]
                fq = fp + dx * pn[w, 0] + dy * pn[w, 1]
                if (fp > _EPS and fq > _EPS) or (fp < -_EPS and fq < -_EPS):
                    continue
                if abs(fp) <= _EPS:
                    continue  # starts on the plane: counted by the leg that ended there
                t = fp / (fp - fq)
                uu = (px + t * dx - pa[w, 0]) * pu[w, 0] + (py + t * dy - pa[w, 1]) * pu[w, 1]
                if uu < -_END_TOL or uu > plen[w] + _END_TOL:
                    continue
                ct = abs(dx * pn[w, 0] + dy * pn[w, 1]) / dl
                _r_te, _r_tm, t_te, t_tm = _slab_nb(eta[w], thick[w], k0, ct)
                pw = 0.5 * (abs(t_te) ** 2 + abs(t_tm) ** 2)
                ph = math.atan2(t_te.imag, t_te.real)
                same = -1
                for c in range(n_cross):
                    if abs(cross[c, 0] - t) * dl <= _END_TOL:
                        same = c
                        break
                if same < 0:
                    cross[n_cross, 0] = t
                    cross[n_cross, 1] = pw
                    cross[n_cross, 2] = ph
                    n_cross += 1
                elif pw < cross[same, 1]:
                    cross[same, 1] = pw
                    cross[same, 2] = ph
            for c in range(n_cross):
                power *= cross[c, 1]
                phase += cross[c, 2]
            # Reflection at the end of this leg.
            if leg < k:
                r = seq[s, leg]
                ct = abs(dx * pn[r, 0] + dy * pn[r, 1]) / dl if r < n else abs(dz) / dl
                r_te, r_tm, _t_te, _t_tm = _slab_nb(eta[r], thick[r], k0, ct)
                power *= 0.5 * (abs(r_te) ** 2 + abs(r_tm) ** 2)
                phase += math.atan2(r_te.imag, r_te.real)
        if length <= 0.0:
            continue
        # Angles of departure (tx -> first node) and arrival (rx -> previous node).
        ax, ay, az = nodes[1, 0] - tx[0], nodes[1, 1] - tx[1], nodes[1, 2] - tx[2]
        aod_az = math.degrees(math.atan2(ax, ay)) % 360.0
        aod_zen = math.degrees(math.atan2(math.sqrt(ax * ax + ay * ay), az))
        bx, by, bz = nodes[k, 0] - rx[0], nodes[k, 1] - rx[1], nodes[k, 2] - rx[2]
        aoa_az = math.degrees(math.atan2(bx, by)) % 360.0
        aoa_zen = math.degrees(math.atan2(math.sqrt(bx * bx + by * by), bz))
        g_tx = _gain_db_nb(tx_ant[0] > 0.5, tx_ant[1], tx_ant[2], tx_ant[3],
                           aod_az - tx_boresight, aod_zen)
        fs = wavelength / (4.0 * math.pi * length)
        out[s, 0] = 1.0
        out[s, 1] = power * fs * fs * 10.0 ** (g_tx / 10.0)
        out[s, 2] = phase - k0 * length
        out[s, 3] = length
        out[s, 4] = aod_az
        out[s, 5] = aod_zen
        out[s, 6] = aoa_az
        out[s, 7] = aoa_zen
        for j in range(k):
            pts[s, j, 0] = nodes[j + 1, 0]
            pts[s, j, 1] = nodes[j + 1, 1]
            pts[s, j, 2] = nodes[j + 1, 2]


@numba.njit(cache=True, error_model="numpy")
def _point_gain(i: int, points: NDArray[np.float64], headings: NDArray[np.float64],
                tx: NDArray[np.float64], seq: NDArray[np.int64], order: NDArray[np.int64],
                img: NDArray[np.float64], plane: NDArray[np.int64],
                pa: NDArray[np.float64], pu: NDArray[np.float64],
                pn: NDArray[np.float64], plen: NDArray[np.float64],
                eta: NDArray[np.complex128], thick: NDArray[np.float64],
                bounds: NDArray[np.float64], k0: float, wavelength: float,
                tx_ant: NDArray[np.float64], tx_boresight: float,
                rx_ant: NDArray[np.float64], coherent: bool, result: NDArray[np.float64]
                ) -> None:
    """Fill `result[i, :]`: the linear path gain at point i for each of its headings."""
    n_seq = seq.shape[0]
    out = np.zeros((n_seq, 8))
    pts = np.zeros((n_seq, 2, 3))
    _point_paths(points[i], tx, seq, order, img, plane, pa, pu, pn, plen, eta, thick, bounds,
                 k0, wavelength, tx_ant, tx_boresight, out, pts)
    for h in range(headings.shape[1]):
        acc = 0.0
        re = 0.0
        im = 0.0
        for s in range(n_seq):
            if out[s, 0] == 0.0:
                continue
            g_rx = _gain_db_nb(rx_ant[0] > 0.5, rx_ant[1], rx_ant[2], rx_ant[3],
                               out[s, 6] - headings[i, h], out[s, 7])
            p = out[s, 1] * 10.0 ** (g_rx / 10.0)
            if coherent:
                amp = math.sqrt(p)
                re += amp * math.cos(out[s, 2])
                im += amp * math.sin(out[s, 2])
            else:
                acc += p
        result[i, h] = re * re + im * im if coherent else acc


@numba.njit(cache=True, error_model="numpy")
def _gain_serial(points: NDArray[np.float64], headings: NDArray[np.float64],
                tx: NDArray[np.float64], seq: NDArray[np.int64], order: NDArray[np.int64],
                img: NDArray[np.float64], plane: NDArray[np.int64],
                pa: NDArray[np.float64], pu: NDArray[np.float64],
                pn: NDArray[np.float64], plen: NDArray[np.float64],
                eta: NDArray[np.complex128], thick: NDArray[np.float64],
                bounds: NDArray[np.float64], k0: float, wavelength: float,
                tx_ant: NDArray[np.float64], tx_boresight: float,
                rx_ant: NDArray[np.float64], coherent: bool) -> NDArray[np.float64]:
    """Linear path gain [N, H] (received / transmitted power, antenna gains included)."""
    result = np.zeros((points.shape[0], headings.shape[1]))
    for i in range(points.shape[0]):
        _point_gain(i, points, headings, tx, seq, order, img, plane, pa, pu, pn, plen, eta,
                    thick, bounds, k0, wavelength, tx_ant, tx_boresight, rx_ant, coherent,
                    result)
    return result


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _gain_parallel(points: NDArray[np.float64], headings: NDArray[np.float64],
                  tx: NDArray[np.float64], seq: NDArray[np.int64], order: NDArray[np.int64],
                  img: NDArray[np.float64], plane: NDArray[np.int64],
                  pa: NDArray[np.float64], pu: NDArray[np.float64],
                  pn: NDArray[np.float64], plen: NDArray[np.float64],
                  eta: NDArray[np.complex128], thick: NDArray[np.float64],
                  bounds: NDArray[np.float64], k0: float, wavelength: float,
                  tx_ant: NDArray[np.float64], tx_boresight: float,
                  rx_ant: NDArray[np.float64], coherent: bool) -> NDArray[np.float64]:
    """`_gain_serial`, parallel over points (numba threads)."""
    result = np.zeros((points.shape[0], headings.shape[1]))
    for i in numba.prange(points.shape[0]):
        _point_gain(i, points, headings, tx, seq, order, img, plane, pa, pu, pn, plen, eta,
                    thick, bounds, k0, wavelength, tx_ant, tx_boresight, rx_ant, coherent,
                    result)
    return result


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
        kernel = _gain_parallel if self.parallel and len(pts) >= _PARALLEL_MIN else _gain_serial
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
        _point_paths(rx, a.tx, a.seq, a.order, a.img, a.plane, a.pa, a.pu, a.pn, a.plen, a.eta,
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
