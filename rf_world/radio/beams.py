"""The plan-view image tree of the transmitter: 2-D beam tracing over the wall panels.

Walls are vertical and span floor to ceiling, so a 3-D path factors into its plan-view path
(a sequence of wall reflections) and a vertical bounce pattern (floor/ceiling, see
`rf_world.radio.vertical`). This module finds the plan-view sequences, as a tree of images.

Node 0 is the transmitter. A child mirrors its parent's image in one more panel; it exists only
where the parent's beam reaches that panel. A node's *window* is the part of its panel that
the beam passes through, and its beam is the wedge from its image through the window, beyond
the panel. A receiver point lies in a node's beam exactly when the back-traced path of that
node's sequence hits every panel inside its window, so checking a path is one wedge test.
Walls do not occlude (the radio model lets waves through them with their slab loss), so beams
are split by geometry only, never cut.

Pruning ("cannot matter"): every path of a node is at least `dmin` long (the distance from the
image to its window, by the mirror symmetry the unfolded length up to the window), crosses
every wall that cuts all of the node's legs (each keeps at most its best transmission over all
angles) and keeps at most the best reflection coefficient over the incidence angles its window
allows (`cert`, the product). A node whose bound `gain_max * cert * (lambda / (4 pi dmin))^2`
is below `floor_gain` is dropped with all its descendants (they are longer, cross the same
walls and reflect once more).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["build_tree", "certain_transmission", "leg_candidates", "node_candidates",
           "reflection_bound"]

_EPS = 1e-9
_MIN_WINDOW_M = 1e-6  # windows shorter than this carry no path worth tracing


@numba.njit(cache=True, inline="always")
def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@numba.njit(cache=True)
def certain_transmission(xs: NDArray[np.float64], ys: NDArray[np.float64], n_from: int,
                         ex0: int, ex1: int, pa: NDArray[np.float64], pu: NDArray[np.float64],
                         pn: NDArray[np.float64], plen: NDArray[np.float64],
                         plane: NDArray[np.int64], t_normal: NDArray[np.float64]) -> float:
    """Product of the (most favourable) transmissions of the walls that every segment from the
    convex hull of points [0, n_from) to the hull of points [n_from, n) of (xs, ys) crosses:
    an upper bound on what any such segment keeps of its power.

    A wall is crossed by all of them when the two point sets lie strictly on opposite sides of
    its line and it covers every crossing point of the segments between the sets' points (the
    crossing points of all the segments span exactly that range). Walls on planes `ex0`/`ex1`
    (the reflectors at the two ends) are skipped.
    """
    out = 1.0
    n = xs.shape[0]
    for w in range(pa.shape[0]):
        if plane[w] == ex0 or plane[w] == ex1:
            continue
        nx, ny = pn[w, 0], pn[w, 1]
        side = 0.0
        ok = True
        for i in range(n):
            f = (xs[i] - pa[w, 0]) * nx + (ys[i] - pa[w, 1]) * ny
            want = 1.0 if i < n_from else -1.0
            if i == 0:
                side = 1.0 if f > 0.0 else -1.0
            if side * want * f <= _EPS:
                ok = False
                break
        if not ok:
            continue
        for i in range(n_from):
            fp = (xs[i] - pa[w, 0]) * nx + (ys[i] - pa[w, 1]) * ny
            for j in range(n_from, n):
                fq = (xs[j] - pa[w, 0]) * nx + (ys[j] - pa[w, 1]) * ny
                t = fp / (fp - fq)
                u = ((xs[i] + t * (xs[j] - xs[i]) - pa[w, 0]) * pu[w, 0]
                     + (ys[i] + t * (ys[j] - ys[i]) - pa[w, 1]) * pu[w, 1])
                if u < 0.0 or u > plen[w]:
                    ok = False
        if ok:
            out *= t_normal[w]
    return out


@numba.njit(cache=True)
def _clip(ax: float, ay: float, bx: float, by: float, g: NDArray[np.float64], n_g: int
          ) -> tuple[float, float]:
    """Clip segment A-B to the half-planes g[k] = (ox, oy, mx, my): (X - o) . m >= 0.

    Returns the parameter interval (t0, t1) along A-B; empty when t0 >= t1.
    """
    t0, t1 = 0.0, 1.0
    for k in range(n_g):
        ga = (ax - g[k, 0]) * g[k, 2] + (ay - g[k, 1]) * g[k, 3]
        gb = (bx - g[k, 0]) * g[k, 2] + (by - g[k, 1]) * g[k, 3]
        if ga < 0.0 and gb < 0.0:
            return 1.0, 0.0
        if ga < 0.0:
            t0 = max(t0, ga / (ga - gb))
        elif gb < 0.0:
            t1 = min(t1, ga / (ga - gb))
    return t0, t1


@numba.njit(cache=True)
def reflection_bound(ix: float, iy: float, wx0: float, wy0: float, wx1: float, wy1: float,
                      d_perp: float, dmin: float, z_max: float, r_table: NDArray[np.float64],
                      m: int) -> float:
    """The most a reflection off window [w0, w1] of a ray from image I can keep.

    Plan-view incidence cosines lie in [d_perp / max|W - I|, d_perp / min|W - I|]; a path's
    elevation makes them smaller by at most dmin / sqrt(dmin^2 + z_max^2), z_max bounding the
    vertical unfolded distance of the bounce patterns still allowed.
    """
    far = max(math.hypot(wx0 - ix, wy0 - iy), math.hypot(wx1 - ix, wy1 - iy))
    near = max(dmin, _EPS)
    c_hi = min(d_perp / near, 1.0)
    c_lo = d_perp / far * dmin / math.sqrt(dmin * dmin + z_max * z_max)
    n = r_table.shape[1] - 1
    k_lo = max(int(math.floor(c_lo * n)), 0)
    k_hi = min(int(math.ceil(c_hi * n)), n)
    best = 0.0
    for k in range(k_lo, k_hi + 1):
        best = max(best, r_table[m, k])
    return best


@numba.njit(cache=True)
def _seg_dist(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0 if ll <= 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / ll))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


@numba.njit(cache=True)
def build_tree(tx: NDArray[np.float64], pa: NDArray[np.float64], pu: NDArray[np.float64],
               pn: NDArray[np.float64], plen: NDArray[np.float64], plane: NDArray[np.int64],
               t_normal: NDArray[np.float64], r_table: NDArray[np.float64],
               mat: NDArray[np.int64], max_order: int, height_m: float, wavelength: float,
               gain_max: float, floor_gain: float
               ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64],
                          NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The image tree up to `max_order` wall reflections (breadth first, node 0 = `tx`).

    `t_normal[w]`: the most a crossing of wall w keeps; `r_table[m, k]`: the reflected power
    fraction of material m at incidence cosine k / (len - 1). Returns (parent, panel, order,
    img [n, 2], window [n, 4] = (ax, ay, bx, by), cert [n]), `cert` the bound on the power
    fraction every path of the node keeps (certain crossings, most favourable reflections).
    """
    n = pa.shape[0]
    cap = 64
    parent = np.full(cap, -1, dtype=np.int64)
    panel = np.full(cap, -1, dtype=np.int64)
    order = np.zeros(cap, dtype=np.int64)
    img = np.zeros((cap, 2))
    win = np.zeros((cap, 4))
    cert = np.ones(cap)
    img[0, 0], img[0, 1] = tx[0], tx[1]
    win[0, 0], win[0, 1], win[0, 2], win[0, 3] = tx[0], tx[1], tx[0], tx[1]
    count = 1
    g = np.zeros((3, 4))
    hx = np.zeros(4)
    hy = np.zeros(4)
    k_fs = wavelength / (4.0 * math.pi)
    head = 0
    while head < count:
        i = head
        head += 1
        if order[i] >= max_order:
            continue
        ix, iy = img[i, 0], img[i, 1]
        q = panel[i]
        n_g = 0
        if q >= 0:
            s_img = (ix - pa[q, 0]) * pn[q, 0] + (iy - pa[q, 1]) * pn[q, 1]
            sg = -1.0 if s_img > 0.0 else 1.0  # beyond the window: the other side
            g[0, 0], g[0, 1], g[0, 2], g[0, 3] = pa[q, 0], pa[q, 1], sg * pn[q, 0], sg * pn[q, 1]
            ax, ay = win[i, 0] - ix, win[i, 1] - iy
            bx, by = win[i, 2] - ix, win[i, 3] - iy
            s = 1.0 if _cross(ax, ay, bx, by) > 0.0 else -1.0
            # s * cross(a, X - I) >= 0 and s * cross(X - I, b) >= 0, as (X - I) . m >= 0
            g[1, 0], g[1, 1], g[1, 2], g[1, 3] = ix, iy, -s * ay, s * ax
            g[2, 0], g[2, 1], g[2, 2], g[2, 3] = ix, iy, s * by, -s * bx
            n_g = 3
        ex_parent = plane[q] if q >= 0 else -1
        for r in range(n):
            if q >= 0 and plane[r] == plane[q]:
                continue
            s_r = (ix - pa[r, 0]) * pn[r, 0] + (iy - pa[r, 1]) * pn[r, 1]
            if abs(s_r) <= _EPS:
                continue
            ax, ay = pa[r, 0], pa[r, 1]
            bx, by = ax + plen[r] * pu[r, 0], ay + plen[r] * pu[r, 1]
            t0, t1 = _clip(ax, ay, bx, by, g, n_g)
            if (t1 - t0) * plen[r] <= _MIN_WINDOW_M:
                continue
            wx0, wy0 = ax + t0 * (bx - ax), ay + t0 * (by - ay)
            wx1, wy1 = ax + t1 * (bx - ax), ay + t1 * (by - ay)
            dmin = _seg_dist(ix, iy, wx0, wy0, wx1, wy1)
            hx[0], hy[0], hx[1], hy[1] = win[i, 0], win[i, 1], win[i, 2], win[i, 3]
            hx[2], hy[2], hx[3], hy[3] = wx0, wy0, wx1, wy1
            tc = cert[i] * certain_transmission(hx, hy, 2, ex_parent, plane[r], pa, pu, pn,
                                                 plen, plane, t_normal)
            tc *= reflection_bound(ix, iy, wx0, wy0, wx1, wy1, abs(s_r), dmin,
                                    (max_order - order[i]) * height_m, r_table, mat[r])
            fs = k_fs / max(dmin, _EPS)
            if gain_max * tc * fs * fs < floor_gain:
                continue
            if count == cap:
                cap *= 2
                parent = _grow_i(parent, cap, -1)
                panel = _grow_i(panel, cap, -1)
                order = _grow_i(order, cap, 0)
                img = _grow_f(img, cap)
                win = _grow_f(win, cap)
                cert = _grow_f1(cert, cap)
            parent[count] = i
            panel[count] = r
            order[count] = order[i] + 1
            img[count, 0] = ix - 2.0 * s_r * pn[r, 0]
            img[count, 1] = iy - 2.0 * s_r * pn[r, 1]
            win[count, 0], win[count, 1], win[count, 2], win[count, 3] = wx0, wy0, wx1, wy1
            cert[count] = tc
            count += 1
    return (parent[:count].copy(), panel[:count].copy(), order[:count].copy(),
            img[:count].copy(), win[:count].copy(), cert[:count].copy())


@numba.njit(cache=True)
def _grow_i(a: NDArray[np.int64], cap: int, fill: int) -> NDArray[np.int64]:
    out = np.full(cap, fill, dtype=np.int64)
    out[:a.shape[0]] = a
    return out


@numba.njit(cache=True)
def _grow_f(a: NDArray[np.float64], cap: int) -> NDArray[np.float64]:
    out = np.zeros((cap, a.shape[1]))
    out[:a.shape[0]] = a
    return out


@numba.njit(cache=True)
def _grow_f1(a: NDArray[np.float64], cap: int) -> NDArray[np.float64]:
    out = np.ones(cap)
    out[:a.shape[0]] = a
    return out


@numba.njit(cache=True)
def leg_candidates(xs: NDArray[np.float64], ys: NDArray[np.float64], pa: NDArray[np.float64],
                   pu: NDArray[np.float64], pn: NDArray[np.float64], plen: NDArray[np.float64],
                   out: NDArray[np.int64], start: int) -> int:
    """Walls that may cross a segment with end points in the convex hull of (xs, ys): those
    whose bounding box meets the hull's and whose line does not have all of it on one side.
    Written to `out[start:]`; returns the new end."""
    xlo, xhi = xs.min(), xs.max()
    ylo, yhi = ys.min(), ys.max()
    end = start
    for w in range(pa.shape[0]):
        ax, ay = pa[w, 0], pa[w, 1]
        bx, by = ax + plen[w] * pu[w, 0], ay + plen[w] * pu[w, 1]
        if (max(ax, bx) < xlo - _EPS or min(ax, bx) > xhi + _EPS
                or max(ay, by) < ylo - _EPS or min(ay, by) > yhi + _EPS):
            continue
        pos = False
        neg = False
        for i in range(xs.shape[0]):
            f = (xs[i] - ax) * pn[w, 0] + (ys[i] - ay) * pn[w, 1]
            if f > -_EPS:
                pos = True
            if f < _EPS:
                neg = True
        if pos and neg:
            out[end] = w
            end += 1
    return end


@numba.njit(cache=True)
def node_candidates(parent: NDArray[np.int64], win: NDArray[np.float64],
                    pa: NDArray[np.float64], pu: NDArray[np.float64], pn: NDArray[np.float64],
                    plen: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For every node, the walls its incoming leg (parent's window to its window) may cross,
    as CSR arrays (start offsets [n + 1], wall indices)."""
    n_nodes = parent.shape[0]
    n_w = pa.shape[0]
    starts = np.zeros(n_nodes + 1, dtype=np.int64)
    out = np.empty(max(n_nodes * n_w, 1), dtype=np.int64)
    xs = np.empty(4)
    ys = np.empty(4)
    end = 0
    for i in range(1, n_nodes):
        j = parent[i]
        xs[0], ys[0], xs[1], ys[1] = win[j, 0], win[j, 1], win[j, 2], win[j, 3]
        xs[2], ys[2], xs[3], ys[3] = win[i, 0], win[i, 1], win[i, 2], win[i, 3]
        end = leg_candidates(xs, ys, pa, pu, pn, plen, out, end)
        starts[i + 1] = end
    return starts, out[:end].copy()
