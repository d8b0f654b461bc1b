"""The numba kernels of `rf_world.radio.paths`: per-point path finding and summation.

Arrays come from `paths._SceneArrays`: reflector sequences with their transmitter images, plane
ids, wall panels (origin `pa`, unit direction `pu`, unit normal `pn`, length `plen`), complex
permittivities and thicknesses of every reflector (panels, then floor, then ceiling), plan
bounds and antenna parameters. The physics is described in `paths`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from rf_world.radio.antennas import _element_gain_db
from rf_world.radio.materials import _slab

__all__ = ["gain_parallel", "gain_serial", "point_paths"]

_EPS = 1e-9
_END_TOL = 1e-7  # m: wall ends are closed this much beyond their end points

_slab_nb = numba.njit(cache=True, inline="always", error_model="numpy")(_slab)
_gain_db_nb = numba.njit(cache=True, inline="always", error_model="numpy")(_element_gain_db)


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
def point_paths(rx: NDArray[np.float64], tx: NDArray[np.float64], seq: NDArray[np.int64],
                order: NDArray[np.int64], img: NDArray[np.float64], plane: NDArray[np.int64],
                pa: NDArray[np.float64], pu: NDArray[np.float64], pn: NDArray[np.float64],
                plen: NDArray[np.float64], eta: NDArray[np.complex128],
                thick: NDArray[np.float64], bounds: NDArray[np.float64], k0: float,
                wavelength: float, tx_ant: NDArray[np.float64], tx_boresight: float,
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
    point_paths(points[i], tx, seq, order, img, plane, pa, pu, pn, plen, eta, thick, bounds,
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
def gain_serial(points: NDArray[np.float64], headings: NDArray[np.float64],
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
def gain_parallel(points: NDArray[np.float64], headings: NDArray[np.float64],
                  tx: NDArray[np.float64], seq: NDArray[np.int64], order: NDArray[np.int64],
                  img: NDArray[np.float64], plane: NDArray[np.int64],
                  pa: NDArray[np.float64], pu: NDArray[np.float64],
                  pn: NDArray[np.float64], plen: NDArray[np.float64],
                  eta: NDArray[np.complex128], thick: NDArray[np.float64],
                  bounds: NDArray[np.float64], k0: float, wavelength: float,
                  tx_ant: NDArray[np.float64], tx_boresight: float,
                  rx_ant: NDArray[np.float64], coherent: bool) -> NDArray[np.float64]:
    """`gain_serial`, parallel over points (numba threads)."""
    result = np.zeros((points.shape[0], headings.shape[1]))
    for i in numba.prange(points.shape[0]):
        _point_gain(i, points, headings, tx, seq, order, img, plane, pa, pu, pn, plen, eta,
                    thick, bounds, k0, wavelength, tx_ant, tx_boresight, rx_ant, coherent,
                    result)
    return result
