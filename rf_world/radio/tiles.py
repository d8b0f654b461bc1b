"""Culling per patch of the plan: which image-tree nodes can matter for a box of points.

The kernel evaluates receiver points in small square patches (boxes). For each box it keeps
only the nodes whose beam meets the box (a separating-axis test on the beam's three lines and
the box's two axes) and whose power bound at the box reaches `floor_gain`. The bound narrows
the node's beam to the box first: the box is projected from the last image onto the last
window, that sub-window from the image before onto the window before, and so on; every leg
between consecutive sub-windows then pays the walls it certainly crosses, every reflection
its most favourable coefficient over the sub-window's incidence angles. Without the narrowing
a long window (an outer wall) would reach every box of the building with almost no loss.

For each kept node it also lists the walls the last leg (window to a point of the box) may
cross, so that the kernel tests only those.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from rf_world.radio.beams import certain_transmission, leg_candidates, reflection_bound

__all__ = ["last_leg_candidates", "tile_nodes"]

_EPS = 1e-9


@numba.njit(cache=True, inline="always")
def _project(ix: float, iy: float, x: float, y: float, q: int, pa: NDArray[np.float64],
             pu: NDArray[np.float64]) -> float:
    """Parameter along panel q's line where the line from image I through (x, y) meets it."""
    dx, dy = x - ix, y - iy
    den = dx * pu[q, 1] - dy * pu[q, 0]
    if abs(den) <= 1e-15:
        return math.inf if dx * pu[q, 0] + dy * pu[q, 1] > 0.0 else -math.inf
    return -(dx * (pa[q, 1] - iy) - dy * (pa[q, 0] - ix)) / den


@numba.njit(cache=True)
def _box_bound(node: int, xs: NDArray[np.float64], ys: NDArray[np.float64],
               scene: tuple) -> float:
    """Bound on the power fraction (walls and reflections) of node's paths into the box with
    corners (xs[:4], ys[:4]); 0 when the narrowed beam misses the box."""
    (tx, parent, panel, order, img, win, cert, pa, pu, pn, plen, plane, mat, t_max, lut,
     slab_mat, vz, vn, vsign, max_order, k0, wavelength, tx_ant, tx_boresight, gain_max,
     floor_gain, cand_start, cand, height) = scene
    hx = np.empty(6)
    hy = np.empty(6)
    for c in range(4):
        hx[c], hy[c] = xs[c], ys[c]
    n_pts = 4
    out = 1.0
    j = node
    while j > 0:
        q = panel[j]
        ix, iy = img[j, 0], img[j, 1]
        s_img = (ix - pa[q, 0]) * pn[q, 0] + (iy - pa[q, 1]) * pn[q, 1]
        # Window parameters along the panel, then narrowed to what the points can see.
        w0 = (win[j, 0] - pa[q, 0]) * pu[q, 0] + (win[j, 1] - pa[q, 1]) * pu[q, 1]
        w1 = (win[j, 2] - pa[q, 0]) * pu[q, 0] + (win[j, 3] - pa[q, 1]) * pu[q, 1]
        lo, hi = min(w0, w1), max(w0, w1)
        beyond = True
        u_lo, u_hi = math.inf, -math.inf
        for c in range(n_pts):
            f = (hx[c] - pa[q, 0]) * pn[q, 0] + (hy[c] - pa[q, 1]) * pn[q, 1]
            if f * s_img >= 0.0:
                beyond = False
                break
            u = _project(ix, iy, hx[c], hy[c], q, pa, pu)
            u_lo, u_hi = min(u_lo, u), max(u_hi, u)
        if beyond:
            lo, hi = max(lo, u_lo), min(hi, u_hi)
            if lo > hi + 1e-9:
                return 0.0
        sx0, sy0 = pa[q, 0] + lo * pu[q, 0], pa[q, 1] + lo * pu[q, 1]
        sx1, sy1 = pa[q, 0] + hi * pu[q, 0], pa[q, 1] + hi * pu[q, 1]
        hx[n_pts], hy[n_pts] = sx0, sy0
        hx[n_pts + 1], hy[n_pts + 1] = sx1, sy1
        ex_after = -1 if j == node else plane[panel[_child_on_path(node, j, parent)]]
        out *= certain_transmission(hx[:n_pts + 2], hy[:n_pts + 2], n_pts, plane[q], ex_after,
                                    pa, pu, pn, plen, plane, t_max)
        d_perp = abs(s_img)
        dmin = _seg_dist(ix, iy, sx0, sy0, sx1, sy1)
        out *= reflection_bound(ix, iy, sx0, sy0, sx1, sy1, d_perp, dmin,
                                (max_order - order[j] + 1) * (height + 1.0), lut[:, :, 0], mat[q])
        # The sub-window becomes the far end of the leg before.
        hx[0], hy[0], hx[1], hy[1] = sx0, sy0, sx1, sy1
        n_pts = 2
        j = parent[j]
    # The first leg: from the transmitter.
    hx[n_pts], hy[n_pts] = tx[0], tx[1]
    first = plane[panel[_child_on_path(node, 0, parent)]] if node > 0 else -1
    out *= certain_transmission(hx[:n_pts + 1], hy[:n_pts + 1], n_pts, first, -1, pa, pu, pn,
                                plen, plane, t_max)
    return out


@numba.njit(cache=True, inline="always")
def _child_on_path(node: int, ancestor: int, parent: NDArray[np.int64]) -> int:
    """The child of `ancestor` on the way from the root to `node`."""
    j = node
    while parent[j] != ancestor:
        j = parent[j]
    return j


@numba.njit(cache=True, inline="always")
def _seg_dist(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0 if ll <= 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / ll))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


@numba.njit(cache=True, error_model="numpy")
def tile_nodes(xlo: float, ylo: float, xhi: float, yhi: float, scene: tuple,
               cands: NDArray[np.int64], n_cands: int, out: NDArray[np.int64]) -> int:
    """Of the nodes `cands[:n_cands]`, those that can matter for the box [xlo, xhi] x
    [ylo, yhi]; node 0 (the direct path) always first. Returns the count written to `out`
    (which may be `cands` itself: it is filled in order)."""
    (tx, parent, panel, order, img, win, cert, pa, pu, pn, plen, plane, mat, t_max, lut,
     slab_mat, vz, vn, vsign, max_order, k0, wavelength, tx_ant, tx_boresight, gain_max,
     floor_gain, cand_start, cand, height) = scene
    k_fs = wavelength / (4.0 * math.pi)
    cx = np.array([xlo, xhi, xhi, xlo])
    cy = np.array([ylo, ylo, yhi, yhi])
    out[0] = 0
    count = 1
    for ci in range(n_cands):
        node = cands[ci]
        if node == 0:
            continue
        ix, iy = img[node, 0], img[node, 1]
        ddx = max(xlo - ix, 0.0, ix - xhi)
        ddy = max(ylo - iy, 0.0, iy - yhi)
        fs = k_fs / max(math.hypot(ddx, ddy), _EPS)
        if gain_max * cert[node] * fs * fs < floor_gain:
            continue
        if not _beam_meets_box(node, cx, cy, xlo, ylo, xhi, yhi, img, win, panel, pa, pn):
            continue
        if gain_max * _box_bound(node, cx, cy, scene) * fs * fs < floor_gain:
            continue
        out[count] = node
        count += 1
    return count


@numba.njit(cache=True)
def _beam_meets_box(node: int, cx: NDArray[np.float64], cy: NDArray[np.float64], xlo: float,
                    ylo: float, xhi: float, yhi: float, img: NDArray[np.float64],
                    win: NDArray[np.float64], panel: NDArray[np.int64],
                    pa: NDArray[np.float64], pn: NDArray[np.float64]) -> bool:
    """Separating-axis test of the node's beam (beyond its window, inside the wedge from its
    image through the window) against the box with corners (cx, cy)."""
    ix, iy = img[node, 0], img[node, 1]
    q = panel[node]
    s_img = (ix - pa[q, 0]) * pn[q, 0] + (iy - pa[q, 1]) * pn[q, 1]
    sg = -1.0 if s_img > 0.0 else 1.0
    ax, ay = win[node, 0] - ix, win[node, 1] - iy
    bx, by = win[node, 2] - ix, win[node, 3] - iy
    s = 1.0 if ax * by - ay * bx > 0.0 else -1.0
    beyond = False
    in1 = False
    in2 = False
    for c in range(4):
        if sg * ((cx[c] - pa[q, 0]) * pn[q, 0] + (cy[c] - pa[q, 1]) * pn[q, 1]) > -_EPS:
            beyond = True
        dx, dy = cx[c] - ix, cy[c] - iy
        if s * (ax * dy - ay * dx) >= -_EPS:
            in1 = True
        if s * (dx * by - dy * bx) >= -_EPS:
            in2 = True
    if not (beyond and in1 and in2):
        return False
    # The beam's extent along x and y: its window corners, unbounded along its rays.
    bxlo = min(win[node, 0], win[node, 2])
    bxhi = max(win[node, 0], win[node, 2])
    bylo = min(win[node, 1], win[node, 3])
    byhi = max(win[node, 1], win[node, 3])
    if ax < 0.0 or bx < 0.0:
        bxlo = -math.inf
    if ax > 0.0 or bx > 0.0:
        bxhi = math.inf
    if ay < 0.0 or by < 0.0:
        bylo = -math.inf
    if ay > 0.0 or by > 0.0:
        byhi = math.inf
    return not (bxhi < xlo - _EPS or bxlo > xhi + _EPS or byhi < ylo - _EPS
                or bylo > yhi + _EPS)


@numba.njit(cache=True, error_model="numpy")
def last_leg_candidates(xlo: float, ylo: float, xhi: float, yhi: float,
                        scene: tuple, nodes: NDArray[np.int64],
                        n_list: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Per listed node, the walls its last leg (window to a point of the box) may cross, as
    CSR arrays (start offsets [n_list + 1], wall indices)."""
    (tx, parent, panel, order, img, win, cert, pa, pu, pn, plen, plane, mat, t_max, lut,
     slab_mat, vz, vn, vsign, max_order, k0, wavelength, tx_ant, tx_boresight, gain_max,
     floor_gain, cand_start, cand, height) = scene
    starts = np.zeros(n_list + 1, dtype=np.int64)
    out = np.empty(max(n_list * pa.shape[0], 1), dtype=np.int64)
    xs = np.array([xlo, xhi, xhi, xlo, 0.0, 0.0])
    ys = np.array([ylo, ylo, yhi, yhi, 0.0, 0.0])
    end = 0
    for nn in range(n_list):
        node = nodes[nn]
        xs[4], ys[4], xs[5], ys[5] = win[node, 0], win[node, 1], win[node, 2], win[node, 3]
        end = leg_candidates(xs, ys, pa, pu, pn, plen, out, end)
        starts[nn + 1] = end
    return starts, out[:end]
