"""The numba kernels of `rf_world.radio.paths`: per-point path evaluation and summation.

For each receiver point the kernel walks the plan-view image tree (`rf_world.radio.beams`):
a node whose beam holds the point gives one plan-view path, back-traced through its windows.
Its legs cross walls (each a P.2040 slab transmission at the actual 3-D incidence angle), its
wall reflections are slab reflections. The path is then combined with every vertical bounce
pattern (`rf_world.radio.vertical`) the reflection order still allows: the unfolded 3-D path
is a straight line of length L = sqrt(L2^2 + Z^2) (L2 plan-view, Z vertical unfolded), whose
horizontal fraction c = L2 / L scales every wall incidence cosine and whose vertical fraction
Z / L is the incidence cosine of every floor/ceiling bounce.

Slab coefficients come from per-material tables over the incidence cosine (`lut`, built by
`paths._SceneArrays`): [material, k, 0..5] = (unpolarised |R|^2, |T|^2, Re/Im R_te,
Re/Im T_te). Paths whose power bound falls below `floor_gain` are abandoned early.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from rf_world.radio.antennas import _element_gain_db
from rf_world.radio.tiles import last_leg_candidates, tile_nodes

__all__ = ["gain_parallel", "gain_serial", "point_records"]

_EPS = 1e-9
_END_TOL = 1e-7  # m: wall ends are closed this much beyond their end points
_MAX_CROSS = 256  # crossings kept per path (more only near degenerate geometry)

_gain_db_nb = numba.njit(cache=True, inline="always", error_model="numpy")(_element_gain_db)


@numba.njit(cache=True, inline="always")
def _lut(lut: NDArray[np.float64], m: int, c: float, col: int) -> float:
    """Linear interpolation of table column `col` of material `m` at incidence cosine c."""
    n = lut.shape[1] - 1
    x = min(max(c, 0.0), 1.0) * n
    k = min(int(x), n - 1)
    f = x - k
    return lut[m, k, col] * (1.0 - f) + lut[m, k + 1, col] * f


@numba.njit(cache=True, inline="always")
def _phase(lut: NDArray[np.float64], m: int, c: float, col: int) -> float:
    return math.atan2(_lut(lut, m, c, col + 1), _lut(lut, m, c, col))


@numba.njit(cache=True, error_model="numpy")
def _point(rx: NDArray[np.float64], heads: NDArray[np.float64], tx: NDArray[np.float64],
           parent: NDArray[np.int64], panel: NDArray[np.int64], order: NDArray[np.int64],
           img: NDArray[np.float64], win: NDArray[np.float64], cert: NDArray[np.float64],
           pa: NDArray[np.float64], pu: NDArray[np.float64], pn: NDArray[np.float64],
           plen: NDArray[np.float64], plane: NDArray[np.int64], mat: NDArray[np.int64],
           t_max: NDArray[np.float64], lut: NDArray[np.float64], slab_mat: int,
           vz: NDArray[np.float64], vn: NDArray[np.int64], vsign: NDArray[np.float64],
           max_order: int, k0: float, wavelength: float, tx_ant: NDArray[np.float64],
           tx_boresight: float, rx_ant: NDArray[np.float64], gain_max: float,
           floor_gain: float, coherent: bool, acc: NDArray[np.float64],
           nodes: NDArray[np.int64], n_nodes: int, cand_start: NDArray[np.int64],
           cand: NDArray[np.int64], last_start: NDArray[np.int64], last: NDArray[np.int64],
           record: bool, rec: NDArray[np.float64], rec_pts: NDArray[np.float64]) -> int:
    """Sum every path at `rx` into `acc[h]` (power, or re/im pairs at [h, 0:2] if coherent).

    Only the nodes `nodes[:n_nodes]` are tried. The walls a leg may cross: for a node's
    incoming leg `cand[cand_start[node]:cand_start[node + 1]]`, for the last leg (to `rx`) of
    the nn-th node tried `last[last_start[nn]:last_start[nn + 1]]`.

    With `record`, also store each path in `rec` (node, pattern, power gain without the
    receiver antenna, phase, length, aod az/zen, aoa az/zen) and its plan-view points in
    `rec_pts`; returns the number of paths.
    """
    n_pat = vz.shape[0]
    k_fs = wavelength / (4.0 * math.pi)
    pts = np.empty((max_order + 2, 2))
    cross_t = np.empty(_MAX_CROSS)
    cross_m = np.empty(_MAX_CROSS, dtype=np.int64)
    cross_c = np.empty(_MAX_CROSS)
    refl_c = np.empty(max_order + 1)
    chain = np.empty(max_order + 1, dtype=np.int64)
    n_rec = 0
    px, py, pz = rx[0], rx[1], rx[2]
    for nn in range(n_nodes):
        node = nodes[nn]
        k = order[node]
        if node > 0:
            q = panel[node]
            ix, iy = img[node, 0], img[node, 1]
            s_img = (ix - pa[q, 0]) * pn[q, 0] + (iy - pa[q, 1]) * pn[q, 1]
            s_rx = (px - pa[q, 0]) * pn[q, 0] + (py - pa[q, 1]) * pn[q, 1]
            if not ((s_img > _EPS and s_rx < -_EPS) or (s_img < -_EPS and s_rx > _EPS)):
                continue
            ax, ay = win[node, 0] - ix, win[node, 1] - iy
            bx, by = win[node, 2] - ix, win[node, 3] - iy
            dx, dy = px - ix, py - iy
            s = ax * by - ay * bx
            c1 = ax * dy - ay * dx
            c2 = dx * by - dy * bx
            tol = 1e-12 * (abs(s) + 1.0)
            if s > 0.0:
                if c1 < -tol or c2 < -tol:
                    continue
            elif c1 > tol or c2 > tol:
                continue
        l2 = math.hypot(px - img[node, 0], py - img[node, 1])
        fs = k_fs / max(l2, _EPS)
        floor = floor_gain if node > 0 else 0.0  # the direct path is always traced
        if gain_max * cert[node] * fs * fs < floor:
            continue
        # Back-trace the reflection points, receiver first.
        j = node
        for d in range(k, 0, -1):
            chain[d] = j
            j = parent[j]
        pts[k + 1, 0], pts[k + 1, 1] = px, py
        pts[0, 0], pts[0, 1] = tx[0], tx[1]
        ok = True
        for d in range(k, 0, -1):
            j = chain[d]
            q = panel[j]
            cx, cy = pts[d + 1, 0], pts[d + 1, 1]
            fp = (cx - pa[q, 0]) * pn[q, 0] + (cy - pa[q, 1]) * pn[q, 1]
            fq = (img[j, 0] - pa[q, 0]) * pn[q, 0] + (img[j, 1] - pa[q, 1]) * pn[q, 1]
            # Strictly on the far side, as the receiver: a reflection point on the plane of
            # the reflector before it (a corner) is no path, whichever end the trace starts.
            if not ((fp > _EPS and fq < -_EPS) or (fp < -_EPS and fq > _EPS)):
                ok = False
                break
            t = fp / (fp - fq)
            xx = cx + t * (img[j, 0] - cx)
            yy = cy + t * (img[j, 1] - cy)
            uu = (xx - pa[q, 0]) * pu[q, 0] + (yy - pa[q, 1]) * pu[q, 1]
            if uu < -_END_TOL or uu > plen[q] + _END_TOL:
                ok = False
                break
            pts[d, 0], pts[d, 1] = xx, yy
        if not ok:
            continue
        # Walls crossed by each plan-view leg (incidence cosine in plan view).
        bound = gain_max * fs * fs
        n_cross = 0
        for leg in range(k + 1):
            x0, y0 = pts[leg, 0], pts[leg, 1]
            ddx, ddy = pts[leg + 1, 0] - x0, pts[leg + 1, 1] - y0
            dl = math.hypot(ddx, ddy)
            if leg < k:
                q = panel[chain[leg + 1]]
                refl_c[leg] = abs(ddx * pn[q, 0] + ddy * pn[q, 1]) / dl if dl > 0.0 else 1.0
            if dl <= 0.0:
                continue
            # The planes reflecting at this leg's two ends are skipped; a node on another
            # wall's plane counts that wall once, for the leg ending there. Walls crossed at
            # one point (a corner, a T junction) count once, with the strongest loss.
            ex0 = plane[panel[chain[leg]]] if leg > 0 else -1
            ex1 = plane[panel[chain[leg + 1]]] if leg < k else -1
            first = n_cross
            if leg < k:
                c_lo, c_hi = cand_start[chain[leg + 1]], cand_start[chain[leg + 1] + 1]
            else:
                c_lo, c_hi = last_start[nn], last_start[nn + 1]
            for ci in range(c_lo, c_hi):
                w = cand[ci] if leg < k else last[ci]
                if plane[w] == ex0 or plane[w] == ex1:
                    continue
                fp = (x0 - pa[w, 0]) * pn[w, 0] + (y0 - pa[w, 1]) * pn[w, 1]
                fq = fp + ddx * pn[w, 0] + ddy * pn[w, 1]
                if (fp > _EPS and fq > _EPS) or (fp < -_EPS and fq < -_EPS):
                    continue
                if abs(fp) <= _EPS:
                    continue
                t = fp / (fp - fq)
                uu = (x0 + t * ddx - pa[w, 0]) * pu[w, 0] + (y0 + t * ddy - pa[w, 1]) * pu[w, 1]
                if uu < -_END_TOL or uu > plen[w] + _END_TOL:
                    continue
                ct = abs(ddx * pn[w, 0] + ddy * pn[w, 1]) / dl
                same = -1
                for c in range(first, n_cross):
                    if abs(cross_t[c] - t) * dl <= _END_TOL:
                        same = c
                        break
                if same < 0:
                    if n_cross == _MAX_CROSS:
                        continue
                    cross_t[n_cross] = t
                    cross_m[n_cross] = mat[w]
                    cross_c[n_cross] = ct
                    n_cross += 1
                    bound *= t_max[w]
                    if bound < floor:
                        break
                elif _lut(lut, mat[w], ct, 1) < _lut(lut, cross_m[same], cross_c[same], 1):
                    cross_m[same] = mat[w]
                    cross_c[same] = ct
            if bound < floor:
                break
        if bound < floor:
            continue
        # Departure azimuth: first plan-view leg; arrival azimuth: toward the previous point.
        ax, ay = pts[1, 0] - tx[0], pts[1, 1] - tx[1]
        aod_az = math.degrees(math.atan2(ax, ay)) % 360.0
        bx, by = pts[k, 0] - px, pts[k, 1] - py
        aoa_az = math.degrees(math.atan2(bx, by)) % 360.0
        want_phase = coherent or record
        tx_dir = tx_ant[0] > 0.5
        rx_dir = rx_ant[0] > 0.5
        g_tx_omni = 10.0 ** (tx_ant[1] / 10.0)
        g_rx_omni = 10.0 ** (rx_ant[1] / 10.0)
        for p in range(n_pat):
            nv = vn[p]
            if nv + k > max_order:
                continue
            dz_aoa = vz[p] - pz
            zz = abs(dz_aoa)
            length = math.sqrt(l2 * l2 + zz * zz)
            if length <= 0.0:
                continue
            c3 = l2 / length
            power = 1.0
            phase = 0.0
            for c in range(n_cross):
                cc = cross_c[c] * c3
                power *= _lut(lut, cross_m[c], cc, 1)
                if want_phase:
                    phase += _phase(lut, cross_m[c], cc, 4)
            for d in range(k):
                m = mat[panel[chain[d + 1]]]
                cc = refl_c[d] * c3
                power *= _lut(lut, m, cc, 0)
                if want_phase:
                    phase += _phase(lut, m, cc, 2)
            if nv > 0:
                cv = zz / length
                power *= _lut(lut, slab_mat, cv, 0) ** nv
                if want_phase:
                    phase += nv * _phase(lut, slab_mat, cv, 2)
            aoa_zen = math.degrees(math.atan2(l2, dz_aoa))
            aod_zen = 0.0
            if tx_dir or record:
                dz_aod = (pz - tx[2]) if nv == 0 else vsign[p] * zz
                aod_zen = math.degrees(math.atan2(l2, dz_aod))
            g_tx = g_tx_omni
            if tx_dir:
                g_tx = 10.0 ** (_gain_db_nb(True, tx_ant[1], tx_ant[2], tx_ant[3],
                                            aod_az - tx_boresight, aod_zen) / 10.0)
            fsl = wavelength / (4.0 * math.pi * length)
            gain = power * fsl * fsl * g_tx
            if gain * gain_max < floor:
                continue
            ph = phase - k0 * length
            for h in range(heads.shape[0]):
                pw = gain * g_rx_omni
                if rx_dir:
                    pw = gain * 10.0 ** (_gain_db_nb(True, rx_ant[1], rx_ant[2], rx_ant[3],
                                                     aoa_az - heads[h], aoa_zen) / 10.0)
                if coherent:
                    amp = math.sqrt(pw)
                    acc[h, 0] += amp * math.cos(ph)
                    acc[h, 1] += amp * math.sin(ph)
                else:
                    acc[h, 0] += pw
            if record and n_rec < rec.shape[0]:
                rec[n_rec, 0] = node
                rec[n_rec, 1] = p
                rec[n_rec, 2] = gain
                rec[n_rec, 3] = ph
                rec[n_rec, 4] = length
                rec[n_rec, 5] = aod_az
                rec[n_rec, 6] = aod_zen
                rec[n_rec, 7] = aoa_az
                rec[n_rec, 8] = aoa_zen
                for d in range(k + 2):
                    rec_pts[n_rec, d, 0] = pts[d, 0]
                    rec_pts[n_rec, d, 1] = pts[d, 1]
                n_rec += 1
    return n_rec


@numba.njit(cache=True, error_model="numpy")
def _box(points: NDArray[np.float64], order_idx: NDArray[np.int64], lo: int, hi: int
         ) -> tuple[float, float, float, float]:
    xlo, ylo, xhi, yhi = math.inf, math.inf, -math.inf, -math.inf
    for j in range(lo, hi):
        p = points[order_idx[j]]
        xlo, xhi = min(xlo, p[0]), max(xhi, p[0])
        ylo, yhi = min(ylo, p[1]), max(yhi, p[1])
    return xlo, ylo, xhi, yhi


@numba.njit(cache=True, error_model="numpy")
def _block_gain(c: int, points: NDArray[np.float64], headings: NDArray[np.float64],
                order_idx: NDArray[np.int64], starts: NDArray[np.int64],
                blocks: NDArray[np.int64], scene: tuple, rx_ant: NDArray[np.float64],
                coherent: bool, result: NDArray[np.float64]) -> None:
    """Fill `result` for the points of block c: groups `blocks[c]:blocks[c + 1]`, group g the
    points `order_idx[starts[g]:starts[g + 1]]`. The block's node list is narrowed once, then
    again per group."""
    (tx, parent, panel, order, img, win, cert, pa, pu, pn, plen, plane, mat, t_max, lut,
     slab_mat, vz, vn, vsign, max_order, k0, wavelength, tx_ant, tx_boresight, gain_max,
     floor_gain, cand_start, cand, height) = scene
    g_lo, g_hi = blocks[c], blocks[c + 1]
    xlo, ylo, xhi, yhi = _box(points, order_idx, starts[g_lo], starts[g_hi])
    every = np.arange(parent.shape[0])
    coarse = np.empty(parent.shape[0], dtype=np.int64)
    n_coarse = tile_nodes(xlo, ylo, xhi, yhi, scene, every, every.shape[0], coarse)
    nodes = np.empty(n_coarse, dtype=np.int64)
    rec = np.zeros((0, 9))
    rec_pts = np.zeros((0, 1, 2))
    acc = np.zeros((headings.shape[1], 2))
    for g in range(g_lo, g_hi):
        lo, hi = starts[g], starts[g + 1]
        xlo, ylo, xhi, yhi = _box(points, order_idx, lo, hi)
        n_list = tile_nodes(xlo, ylo, xhi, yhi, scene, coarse, n_coarse, nodes)
        last_start, last = last_leg_candidates(xlo, ylo, xhi, yhi, scene, nodes, n_list)
        for j in range(lo, hi):
            i = order_idx[j]
            acc[:] = 0.0
            _point(points[i], headings[i], tx, parent, panel, order, img, win, cert, pa, pu,
                   pn, plen, plane, mat, t_max, lut, slab_mat, vz, vn, vsign, max_order, k0,
                   wavelength, tx_ant, tx_boresight, rx_ant, gain_max, floor_gain, coherent,
                   acc, nodes, n_list, cand_start, cand, last_start, last, False, rec, rec_pts)
            for h in range(headings.shape[1]):
                if coherent:
                    result[i, h] = acc[h, 0] * acc[h, 0] + acc[h, 1] * acc[h, 1]
                else:
                    result[i, h] = acc[h, 0]


@numba.njit(cache=True, error_model="numpy")
def gain_serial(points: NDArray[np.float64], headings: NDArray[np.float64],
                order_idx: NDArray[np.int64], starts: NDArray[np.int64],
                blocks: NDArray[np.int64], scene: tuple, rx_ant: NDArray[np.float64],
                coherent: bool) -> NDArray[np.float64]:
    """Linear path gain [N, H] (received / transmitted power, antenna gains included).

    Points come in groups (a small patch of the plan each, `order_idx[starts[g]:starts[g+1]]`)
    and groups in blocks (`blocks`, offsets into the groups); each block and then each group
    narrows the list of image-tree nodes that can reach its points (`rf_world.radio.tiles`).
    """
    result = np.zeros((points.shape[0], headings.shape[1]))
    for c in range(blocks.shape[0] - 1):
        _block_gain(c, points, headings, order_idx, starts, blocks, scene, rx_ant, coherent,
                    result)
    return result


@numba.njit(cache=True, parallel=True, error_model="numpy")
def gain_parallel(points: NDArray[np.float64], headings: NDArray[np.float64],
                  order_idx: NDArray[np.int64], starts: NDArray[np.int64],
                  blocks: NDArray[np.int64], scene: tuple, rx_ant: NDArray[np.float64],
                  coherent: bool) -> NDArray[np.float64]:
    """`gain_serial`, parallel over blocks (numba threads)."""
    result = np.zeros((points.shape[0], headings.shape[1]))
    for c in numba.prange(blocks.shape[0] - 1):
        _block_gain(c, points, headings, order_idx, starts, blocks, scene, rx_ant, coherent,
                    result)
    return result


@numba.njit(cache=True, error_model="numpy")
def point_records(rx: NDArray[np.float64], scene: tuple,
                  capacity: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Every path at one point: `rec` [n, 9] and plan-view points [n, order + 2, 2]."""
    (tx, parent, panel, order, img, win, cert, pa, pu, pn, plen, plane, mat, t_max, lut,
     slab_mat, vz, vn, vsign, max_order, k0, wavelength, tx_ant, tx_boresight, gain_max,
     floor_gain, cand_start, cand, height) = scene
    heads = np.zeros(1)
    acc = np.zeros((1, 2))
    rec = np.zeros((capacity, 9))
    rec_pts = np.zeros((capacity, max_order + 2, 2))
    omni = np.array([0.0, 0.0, 65.0, 30.0])
    nodes = np.arange(parent.shape[0])
    last_start, last = last_leg_candidates(rx[0], rx[1], rx[0], rx[1], scene, nodes,
                                           parent.shape[0])
    n = _point(rx, heads, tx, parent, panel, order, img, win, cert, pa, pu, pn, plen, plane,
               mat, t_max, lut, slab_mat, vz, vn, vsign, max_order, k0, wavelength, tx_ant,
               tx_boresight, omni, gain_max, floor_gain, False, acc, nodes, parent.shape[0],
               cand_start, cand, last_start, last, True, rec, rec_pts)
    return rec[:n].copy(), rec_pts[:n].copy()
