"""The one wall rule: exhaustive sweep over every mission and property tests.

The sweep checks the allowed-move table with an independent computation: the exact minimum
distance between the flown segment and each wall rectangle (segment-segment distances to the
four edges, and containment), which must stay above the drone's radius.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rf_world.geometry import FloorPlanGeometry
from rf_world.grid import ACTIONS, GridSpec, SearchGrid
from rf_world.mission import Floorplan, load_mission

MISSIONS = sorted(Path(__file__).resolve().parents[2].joinpath("missions").glob("*.yaml"))


def _seg_seg_distance(p0, p1, q0, q1) -> np.ndarray:
    """Exact distances between segments p0p1 [M,2] and q0q1 [E,2], shape [M, E]."""
    p0, p1 = p0[:, None, :], p1[:, None, :]
    q0, q1 = q0[None], q1[None]

    def point_seg(p, a, b):
        ab = b - a
        t = np.clip(np.sum((p - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-300), 0, 1)
        return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    d = np.minimum.reduce([point_seg(p0, q0, q1), point_seg(p1, q0, q1),
                           point_seg(q0, p0, p1), point_seg(q1, p0, p1)])
    r, s = p1 - p0, q1 - q0
    den = cross(r, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(q0 - p0, s) / den
        u = cross(q0 - p0, r) / den
    hit = (den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    return np.where(hit, 0.0, d)


def _min_distance_to_walls(geo: FloorPlanGeometry, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    rects = geo.wall_rectangles
    q0 = rects.reshape(-1, 2)
    q1 = np.roll(rects, -1, axis=1).reshape(-1, 2)
    d = _seg_seg_distance(a, b, q0, q1).min(axis=1)
    inside = geo.inside_wall(a) | geo.inside_wall(b)
    return np.where(inside, 0.0, d)


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_sweep_no_allowed_move_crosses_or_touches_a_wall(path: Path) -> None:
    m = load_mission(path)
    grid = SearchGrid(m)
    centers = grid.spec.centers()
    iy, ix = np.nonzero(grid.free)
    assert iy.size > 1000
    for a, (dx, dy) in enumerate(ACTIONS):
        ok = grid.allowed[iy, ix, a]
        start = centers[iy[ok], ix[ok]]
        end = start + np.array([dx, dy], float) * grid.spec.spacing_m
        dist = _min_distance_to_walls(grid.geometry, start, end)
        assert np.all(dist > m.uav.radius_m), f"action {a}: a move touches a wall"
        # The target of every allowed move is a free cell.
        assert np.all(grid.free[iy[ok] + dy, ix[ok] + dx])
    # And the rule is not vacuous: blocked moves do come within the radius of a wall.
    blocked = grid.free[iy, ix][:, None] & ~grid.allowed[iy, ix]
    assert blocked.any()


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_no_corner_cutting_and_symmetry(path: Path) -> None:
    grid = SearchGrid(load_mission(path))
    al = grid.allowed
    ny, nx = grid.spec.shape
    for a, (dx, dy) in enumerate(ACTIONS):
        sy, sx = np.nonzero(al[:, :, a])
        back = (a + 4) % 8
        assert np.all(al[sy + dy, sx + dx, back]), "moves must be reversible"
        if a % 2:
            assert np.all(grid.free[sy, sx + dx]) and np.all(grid.free[sy + dy, sx])
    assert ny * nx == grid.next_state.shape[0]


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_straight_line_to_victim_is_blocked_and_all_free_cells_connect(path: Path) -> None:
    m = load_mission(path)
    grid = SearchGrid(m)
    assert not grid.geometry.segment_clear(m.uav.start, m.victim.position, m.uav.radius_m)
    target = np.zeros(grid.spec.shape, bool)
    target[grid.spec.cell_of(*m.victim.position)] = True
    dist = grid.shortest_path_m(target)
    assert np.all(np.isfinite(dist[grid.free])), "every free cell reaches the victim"
    straight = math.dist(m.uav.start, m.victim.position)
    assert dist[grid.spec.cell_of(*m.uav.start)] > straight + 5.0


def test_grid_is_aligned_with_the_start() -> None:
    m = load_mission(MISSIONS[0])
    spec = GridSpec.for_mission(m)
    iy, ix = spec.cell_of(*m.uav.start)
    assert spec.center(iy, ix) == pytest.approx(m.uav.start)
    assert spec.x_m[0] > 0 and spec.x_m[-1] < m.floorplan.size_m[0]
    assert spec.y_m[0] > 0 and spec.y_m[-1] < m.floorplan.size_m[1]


def _box_mission(walls=(), openings=()) -> FloorPlanGeometry:
    fp = Floorplan.model_validate(
        {"size_m": (20.0, 20.0), "walls": tuple(walls), "openings": tuple(openings)})
    return FloorPlanGeometry(fp)


def test_stop_at_wall_keeps_clearance() -> None:
    geo = _box_mission(walls=({"from": (10.0, 0.0), "to": (10.0, 20.0), "thickness_m": 0.2},))
    (x, y), blocked = geo.stop_point((5.0, 5.0), (15.0, 5.0), 0.3)
    assert blocked and y == pytest.approx(5.0)
    assert x == pytest.approx(10.0 - 0.1 - 0.3 - 1e-3, abs=1e-9)
    assert geo.clearance((x, y)) > 0.3
    # From the stop point the drone may move away or along the wall, not into it.
    assert geo.travel((x, y), (x + 1, y), 0.3) == pytest.approx(1e-3, abs=1e-9)  # the margin
    again, blocked_again = geo.stop_point((x, y), (x + 1, y), 0.3)
    assert blocked_again and again == pytest.approx((x, y), abs=1e-9)
    assert geo.travel((x, y), (x - 1, y), 0.3) == pytest.approx(1.0)
    assert geo.travel((x, y), (x, y + 3), 0.3) == pytest.approx(3.0)


def test_door_is_passable_window_is_not() -> None:
    walls = ({"from": (10.0, 0.0), "to": (10.0, 20.0), "thickness_m": 0.2},)
    door = _box_mission(walls, ({"kind": "door", "center": (10.0, 5.0), "width_m": 1.2},))
    window = _box_mission(walls, ({"kind": "window", "center": (10.0, 5.0), "width_m": 1.2},))
    assert door.segment_clear((5.0, 5.0), (15.0, 5.0), 0.3)
    assert not door.segment_clear((5.0, 5.4), (15.0, 5.4), 0.3)  # the disk hits the jamb
    assert not window.segment_clear((5.0, 5.0), (15.0, 5.0), 0.3)
    panels = window.panels()
    assert "glass" in [("concrete", "brick", "plasterboard", "wood", "glass")[i]
                       for i in panels.material]
    assert len(door.panels()) == len(window.panels()) - 1


walls_st = st.lists(
    st.tuples(st.floats(1, 19), st.floats(1, 19), st.floats(1, 19), st.floats(1, 19),
              st.floats(0.05, 0.5)).filter(lambda w: math.dist(w[:2], w[2:4]) > 0.5),
    min_size=1, max_size=4)
point_st = st.tuples(st.floats(0.5, 19.5), st.floats(0.5, 19.5))


@settings(max_examples=150, deadline=None)
@given(walls_st, point_st, point_st, st.floats(0.1, 0.5))
def test_property_stop_point_never_touches_a_wall(walls, a, b, radius) -> None:
    geo = _box_mission(walls=tuple({"from": w[:2], "to": w[2:4], "thickness_m": w[4]}
                                   for w in walls))
    if geo.clearance(a) <= radius:
        return  # the drone cannot be there in the first place
    (x, y), blocked = geo.stop_point(a, b, radius)
    d = _min_distance_to_walls(geo, np.array([a]), np.array([(x, y)]))[0]
    assert d > radius - 1e-9
    if not blocked:
        assert (x, y) == pytest.approx(b)
    else:
        # Stopped for a reason: going 5 cm further along the line would touch a wall.
        L = math.dist(a, b)
        go = math.dist(a, (x, y)) + 0.05
        if go < L:
            t = go / L
            further = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
            d2 = _min_distance_to_walls(geo, np.array([a]), np.array([further]))[0]
            assert d2 <= radius + 1e-6


@settings(max_examples=100, deadline=None)
@given(walls_st, point_st, point_st, st.floats(0.1, 0.5))
def test_property_travel_agrees_with_exact_distance(walls, a, b, radius) -> None:
    geo = _box_mission(walls=tuple({"from": w[:2], "to": w[2:4], "thickness_m": w[4]}
                                   for w in walls))
    if geo.clearance(a) <= radius:
        return
    clear = geo.segment_clear(a, b, radius)
    d = _min_distance_to_walls(geo, np.array([a]), np.array([b]))[0]
    if abs(d - radius) > 1e-6:
        assert clear == (d > radius)
