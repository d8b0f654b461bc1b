"""Higher reflection orders, the beam tree and culling, against an independent brute force.

The reference below is the textbook image method written plainly: every sequence of up to K
reflectors (walls, floor, ceiling; no reflector twice in a row), every transmitter image,
back-tracing from the receiver, exact P.2040 slab coefficients (no tables) on every leg.
The kernel finds its paths differently (plan-view beam tree times vertical bounce patterns,
tabulated slabs, culling); the two must agree.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rf_world.radio import (
    AntennaPattern,
    Propagator,
    Surfaces,
    Transmitter,
    slab_coefficients,
    trace_paths,
)
from rf_world.radio.materials import SPEED_OF_LIGHT_MPS

F = 2.4e9
LAM = SPEED_OF_LIGHT_MPS / F
OMNI = AntennaPattern(directional=False)
H = 3.0
WALLS = [((0.0, 0.0), (12.0, 0.0), 0.2, "concrete"), ((12.0, 0.0), (12.0, 9.0), 0.2, "brick"),
         ((12.0, 9.0), (0.0, 9.0), 0.2, "concrete"), ((0.0, 9.0), (0.0, 0.0), 0.2, "brick"),
         ((5.0, 0.0), (5.0, 4.0), 0.1, "plasterboard"), ((7.0, 6.0), (12.0, 6.0), 0.006, "glass")]


def _unpolarised(material: str, thickness: float, cos_t: float, reflect: bool) -> float:
    deg = math.degrees(math.acos(min(1.0, max(0.0, cos_t))))
    r_te, r_tm, t_te, t_tm = slab_coefficients(material, thickness, F, deg)
    a, b = (r_te, r_tm) if reflect else (t_te, t_tm)
    return float(0.5 * (abs(a) ** 2 + abs(b) ** 2))


def brute_force_gain(tx: tuple[float, float, float], rx: tuple[float, float, float],
                     order: int) -> float:
    """Incoherent path gain by the plain image method over walls + floor (4) + ceiling (5)."""
    n = len(WALLS)
    refl = list(range(n + 2))
    total = 0.0
    for k in range(order + 1):
        for seq in itertools.product(refl, repeat=k):
            if any(a == b for a, b in itertools.pairwise(seq)):
                continue
            total += _sequence_gain(seq, np.array(tx), np.array(rx))
    return total


def _mirror(p: np.ndarray, s: int) -> np.ndarray:
    q = p.copy()
    if s == len(WALLS):
        q[2] = -p[2]
    elif s == len(WALLS) + 1:
        q[2] = 2 * H - p[2]
    else:
        a, b = np.array(WALLS[s][0]), np.array(WALLS[s][1])
        u = (b - a) / np.linalg.norm(b - a)
        nrm = np.array([-u[1], u[0]])
        q[:2] = p[:2] - 2 * ((p[:2] - a) @ nrm) * nrm
    return q


def _plane_value(p: np.ndarray, s: int) -> float:
    if s == len(WALLS):
        return float(p[2])
    if s == len(WALLS) + 1:
        return float(p[2] - H)
    a, b = np.array(WALLS[s][0]), np.array(WALLS[s][1])
    u = (b - a) / np.linalg.norm(b - a)
    return float((p[:2] - a) @ np.array([-u[1], u[0]]))


def _sequence_gain(seq: tuple[int, ...], tx: np.ndarray, rx: np.ndarray) -> float:
    images = [tx]
    for s in seq:
        images.append(_mirror(images[-1], s))
    nodes = [rx]
    for j in range(len(seq) - 1, -1, -1):
        s, p, q = seq[j], nodes[-1], images[j + 1]
        fp, fq = _plane_value(p, s), _plane_value(q, s)
        if fp * fq >= 0:
            return 0.0
        x = p + fp / (fp - fq) * (q - p)
        if s < len(WALLS):
            a, b = np.array(WALLS[s][0]), np.array(WALLS[s][1])
            t = (x[:2] - a) @ (b - a) / float((b - a) @ (b - a))
            if not 0.0 <= t <= 1.0:
                return 0.0
        nodes.append(x)
    nodes.append(tx)
    nodes = nodes[::-1]
    power = 1.0
    length = 0.0
    for leg in range(len(nodes) - 1):
        p0, p1 = nodes[leg], nodes[leg + 1]
        d = p1 - p0
        dl = float(np.linalg.norm(d))
        length += dl
        for w, (a, b, thick, mat) in enumerate(WALLS):
            if (leg > 0 and seq[leg - 1] == w) or (leg < len(seq) and seq[leg] == w):
                continue
            a_, b_ = np.array(a), np.array(b)
            u = (b_ - a_) / np.linalg.norm(b_ - a_)
            nrm = np.array([-u[1], u[0]])
            f0, f1 = (p0[:2] - a_) @ nrm, (p1[:2] - a_) @ nrm
            if f0 * f1 >= 0:
                continue
            x = p0[:2] + f0 / (f0 - f1) * d[:2]
            if 0.0 <= (x - a_) @ u <= np.linalg.norm(b_ - a_):
                power *= _unpolarised(mat, thick, abs(d[:2] @ nrm) / dl, reflect=False)
        if leg < len(seq):
            s = seq[leg]
            if s >= len(WALLS):
                power *= _unpolarised("concrete", 0.2, abs(d[2]) / dl, reflect=True)
            else:
                a_, b_ = np.array(WALLS[s][0]), np.array(WALLS[s][1])
                u = (b_ - a_) / np.linalg.norm(b_ - a_)
                cos_t = abs(d[:2] @ np.array([-u[1], u[0]])) / dl
                power *= _unpolarised(WALLS[s][3], WALLS[s][2], cos_t, reflect=True)
    return power * (LAM / (4 * math.pi * length)) ** 2


SURF = Surfaces.of(WALLS, size_m=(12.0, 9.0), height_m=H, floor=True, ceiling=True)
TX = Transmitter(position_m=(2.5, 6.5, 1.0), power_dbm=0.0, frequency_hz=F)
RX = [(9.5, 2.0, 1.5), (3.5, 1.5, 2.0), (10.0, 7.5, 1.2), (6.3, 4.4, 0.8)]


@pytest.mark.parametrize("order", [1, 2, 3])
def test_kernel_equals_the_brute_force_image_method(order: int) -> None:
    prop = Propagator(SURF, TX, OMNI, reflections=order, floor_gain_db=-400.0)
    got = prop.gain(np.array(RX), 0.0)[:, 0]
    want = [brute_force_gain(TX.position_m, rx, order) for rx in RX]
    np.testing.assert_allclose(10 * np.log10(got), 10 * np.log10(want), atol=0.01)


def test_every_brute_force_path_is_found_once_at_order_4() -> None:
    """Path lengths at order 4: the same multiset as the brute force's valid sequences."""
    rx = np.array(RX[0])
    found = sorted(round(p.length_m, 6) for p in trace_paths(SURF, TX, rx, reflections=4))
    lengths = []
    refl = list(range(len(WALLS) + 2))
    for k in range(5):
        for seq in itertools.product(refl, repeat=k):
            if any(a == b for a, b in itertools.pairwise(seq)):
                continue
            if _sequence_gain(seq, np.array(TX.position_m), rx) > 0.0:
                images = [np.array(TX.position_m)]
                for s in seq:
                    images.append(_mirror(images[-1], s))
                lengths.append(round(float(np.linalg.norm(rx - images[-1])), 6))
    assert found == sorted(lengths)


def test_trace_orders_wall_and_floor_reflections_along_the_path() -> None:
    rx = np.array([9.5, 2.0, 1.5])
    for p in trace_paths(SURF, TX, rx, reflections=3):
        chain = [np.array(TX.position_m), *p.points_m, rx]
        assert sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(chain)) == \
            pytest.approx(p.length_m, rel=1e-9)
        for s, point in zip(p.surfaces, p.points_m, strict=True):
            if s == len(WALLS):
                assert point[2] == pytest.approx(0.0)
            elif s == len(WALLS) + 1:
                assert point[2] == pytest.approx(H)
            else:
                assert abs(_plane_value(point, s)) < 1e-9


def test_culling_changes_nothing_above_the_floor() -> None:
    """A long building: the culled model equals the unculled one wherever a receiver can see
    it (the default sensitivity is -95 dBm) and stays close 15 dB under that."""
    walls = [((x, 0.0), (x, 20.0), 0.2, "concrete") for x in range(10, 200, 10)]
    walls += [((0.0, 0.0), (200.0, 0.0), 0.3, "concrete"), ((0.0, 20.0), (200.0, 20.0), 0.3,
                                                                "concrete")]
    surf = Surfaces.of(walls, size_m=(200.0, 20.0), height_m=H, floor=True, ceiling=True)
    tx = Transmitter(position_m=(4.0, 10.0, 1.0), power_dbm=25.0, frequency_hz=F)
    xs, ys = np.meshgrid(np.arange(1.0, 200.0, 1.0), np.arange(1.0, 20.0, 2.0))
    pts = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1.5)])
    culled = Propagator(surf, tx, OMNI, reflections=2)
    full = Propagator(surf, tx, OMNI, reflections=2, floor_gain_db=-400.0)
    assert culled.n_images < full.n_images
    a = culled.rss_dbm(pts, 0.0)[:, 0]
    b = full.rss_dbm(pts, 0.0)[:, 0]
    visible = b > -95.0
    assert 100 < visible.sum() < len(pts) - 100
    np.testing.assert_allclose(a[visible], b[visible], atol=0.01)
    near = b > -110.0
    np.testing.assert_allclose(a[near], b[near], atol=0.1)
    assert np.all(a <= b + 1e-9)  # culling only ever drops power
    assert np.all(np.isfinite(a))  # the direct path is always traced
