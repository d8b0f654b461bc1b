"""Deterministic propagation against closed forms: Friis, one wall, two-ray, image distances."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from rf_support import small_mission

from rf_world.geometry import FloorPlanGeometry
from rf_world.grid import HEADINGS_DEG, SearchGrid
from rf_world.radio import (
    AntennaPattern,
    Propagator,
    RadioScene,
    Surfaces,
    Transmitter,
    conductivity_s_per_m,
    fspl_db,
    relative_permittivity,
    slab_transmission_loss_db,
    trace_paths,
)

F = 2.4e9
LAM = 299_792_458.0 / F
OMNI = AntennaPattern(directional=False)
TX = Transmitter(position_m=(0.0, -3.0, 1.0), power_dbm=25.0, frequency_hz=F)


def friis_dbm(d: np.ndarray, p_dbm: float = 25.0) -> np.ndarray:
    return p_dbm - 20 * np.log10(4 * np.pi * d / LAM)


def slab_r_scalar(material: str, thickness: float, cos_t: float, f: float = F
                  ) -> tuple[complex, complex]:
    """An independent scalar transcription of P.2040-3 eq. (34)-(37): (R_te, R_tm)."""
    eta = complex(relative_permittivity(material, f),
                  -conductivity_s_per_m(material, f) / (2 * math.pi * f * 8.854187817e-12))
    sin2 = 1 - cos_t ** 2
    root = cmath.sqrt(eta - sin2)
    q = 2 * math.pi * thickness / (299_792_458.0 / f) * root
    out = []
    for rp in ((cos_t - root) / (cos_t + root), (eta * cos_t - root) / (eta * cos_t + root)):
        out.append(rp * (1 - cmath.exp(-2j * q)) / (1 - rp ** 2 * cmath.exp(-2j * q)))
    return out[0], out[1]


def random_points(rng: np.random.Generator, n: int, lo: float, hi: float, z: float
                  ) -> np.ndarray:
    xy = rng.uniform(lo, hi, size=(n, 2))
    return np.column_stack([xy, np.full(n, z)])


def test_free_space_equals_friis_exactly() -> None:
    rng = np.random.default_rng(1)
    pts = random_points(rng, 500, -40, 40, 1.5)
    prop = Propagator(Surfaces.of([]), TX, OMNI, reflections=2)
    d = np.linalg.norm(pts - np.array(TX.position_m), axis=1)
    np.testing.assert_allclose(prop.rss_dbm(pts, 0.0)[:, 0], friis_dbm(d), atol=0.01)


def test_every_cell_of_an_empty_room_equals_friis_without_reflections() -> None:
    m = small_mission()
    scene = RadioScene(m)
    spec = SearchGrid(m).spec
    c = spec.centers().reshape(-1, 2)
    pts = np.column_stack([c, np.full(len(c), 1.5)])
    d = np.linalg.norm(pts - np.array([14.0, 11.0, 1.0]), axis=1)
    rss = scene.rss_dbm(pts, np.zeros(len(pts)))
    np.testing.assert_allclose(rss, friis_dbm(d), atol=0.01)
    assert np.max(np.abs(rss - friis_dbm(d))) < 1e-9


@pytest.mark.parametrize("material,thickness", [("concrete", 0.2), ("brick", 0.1),
                                                ("plasterboard", 0.1), ("glass", 0.006)])
def test_one_wall_between_adds_its_p2040_loss_at_the_actual_angle(material: str,
                                                                  thickness: float) -> None:
    wall = Surfaces.of([((-100.0, 0.0), (100.0, 0.0), thickness, material)])
    prop = Propagator(wall, TX, OMNI, reflections=0)
    rng = np.random.default_rng(2)
    pts = random_points(rng, 200, 0.5, 30, 1.5)
    pts[:, 0] -= 15.0  # x in [-14.5, 15]: many angles, both sides of the normal
    delta = pts - np.array(TX.position_m)
    d = np.linalg.norm(delta, axis=1)
    angle = np.degrees(np.arccos(np.abs(delta[:, 1]) / d))  # from the wall's normal (y axis)
    assert angle.max() > 60  # the test covers oblique incidence
    expected = friis_dbm(d) - slab_transmission_loss_db(material, thickness, F, angle)
    np.testing.assert_allclose(prop.rss_dbm(pts, 0.0)[:, 0], expected, atol=0.01)
    # The same points on the transmitter's side see free space.
    same_side = pts.copy()
    same_side[:, 1] = -3.0 - (pts[:, 1] + 3.0) / 10.0 - 0.5
    d2 = np.linalg.norm(same_side - np.array(TX.position_m), axis=1)
    np.testing.assert_allclose(prop.rss_dbm(same_side, 0.0)[:, 0], friis_dbm(d2), atol=0.01)


@pytest.mark.parametrize("combine", ["incoherent", "coherent"])
def test_one_reflecting_wall_is_the_two_ray_closed_form(combine: str) -> None:
    """Wall along y = 0, transmitter and receivers on the same side (y > 0)."""
    tx = Transmitter(position_m=(2.0, 3.0, 1.0), power_dbm=20.0, frequency_hz=F)
    wall = Surfaces.of([((-100.0, 0.0), (100.0, 0.0), 0.2, "concrete")])
    prop = Propagator(wall, tx, OMNI, reflections=1, combine=combine)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    pts = random_points(rng, 100, 0.5, 20, 1.5)
    t = np.array(tx.position_m)
    image = t * np.array([1.0, -1.0, 1.0])
    d1 = np.linalg.norm(pts - t, axis=1)
    d2 = np.linalg.norm(pts - image, axis=1)
    cos_i = (pts[:, 1] + t[1]) / d2  # the reflected ray's direction cosine to the normal
    expected = []
    for a, b, c in zip(d1, d2, cos_i, strict=True):
        r_te, r_tm = slab_r_scalar("concrete", 0.2, float(c))
        mag2 = (abs(r_te) ** 2 + abs(r_tm) ** 2) / 2
        if combine == "incoherent":
            power = (LAM / (4 * math.pi)) ** 2 * (1 / a ** 2 + mag2 / b ** 2)
        else:
            k = 2 * math.pi / LAM
            gamma = math.sqrt(mag2) * cmath.exp(1j * cmath.phase(r_te))
            field = cmath.exp(-1j * k * a) / a + gamma * cmath.exp(-1j * k * b) / b
            power = (LAM / (4 * math.pi)) ** 2 * abs(field) ** 2
        expected.append(20.0 + 10 * math.log10(power))
    np.testing.assert_allclose(prop.rss_dbm(pts, 0.0)[:, 0], expected, atol=0.01)


def test_floor_reflection_is_the_ground_two_ray() -> None:
    scene = Surfaces.of([], floor=True)
    tx = Transmitter(position_m=(0.0, 0.0, 1.0), power_dbm=25.0, frequency_hz=F)
    prop = Propagator(scene, tx, OMNI, reflections=1)
    x = np.linspace(1, 40, 40)
    pts = np.column_stack([x, np.zeros_like(x), np.full_like(x, 1.5)])
    d1 = np.hypot(x, 0.5)
    d2 = np.hypot(x, 2.5)
    expected = []
    for a, b in zip(d1, d2, strict=True):
        r_te, r_tm = slab_r_scalar("concrete", 0.2, 2.5 / b)
        mag2 = (abs(r_te) ** 2 + abs(r_tm) ** 2) / 2
        expected.append(25 + 10 * math.log10((LAM / (4 * math.pi)) ** 2
                                             * (1 / a ** 2 + mag2 / b ** 2)))
    np.testing.assert_allclose(prop.rss_dbm(pts, 0.0)[:, 0], expected, atol=0.01)


def test_reflected_leg_pays_the_loss_of_the_wall_it_crosses() -> None:
    """Reflect off y = 0 at (5, 0); the second leg crosses a glass partition at x = 7."""
    tx = Transmitter(position_m=(0.0, 2.0, 1.0), power_dbm=25.0, frequency_hz=F)
    walls = Surfaces.of([((-50.0, 0.0), (50.0, 0.0), 0.2, "concrete"),
                         ((7.0, 0.1), (7.0, 1.5), 0.006, "glass")])
    rx = np.array([[10.0, 2.0, 1.5]])
    paths = {p.surfaces: p for p in trace_paths(walls, tx, rx, reflections=1)}
    assert set(paths) == {(), (0,)}  # direct and off the long wall; the pane is too short
    refl = paths[(0,)]
    np.testing.assert_allclose(refl.points_m, [[5.0, 0.0, 1.25]], atol=1e-12)
    leg = np.array([5.0, 2.0, 0.25])
    length = 2 * np.linalg.norm(leg)
    assert refl.length_m == pytest.approx(length)
    r_te, r_tm = slab_r_scalar("concrete", 0.2, 2.0 / np.linalg.norm(leg))
    glass_deg = math.degrees(math.acos(5.0 / np.linalg.norm(leg)))
    expected = ((abs(r_te) ** 2 + abs(r_tm) ** 2) / 2
                * 10 ** (-float(slab_transmission_loss_db("glass", 0.006, F, glass_deg)) / 10)
                * (LAM / (4 * math.pi * length)) ** 2)
    assert 10 * math.log10(refl.power_gain) == pytest.approx(10 * math.log10(expected), abs=0.01)
    # Angles of departure and arrival: down toward the reflection point, up from it.
    assert refl.aod_az_deg == pytest.approx(math.degrees(math.atan2(5, -2)) % 360)
    assert refl.aoa_az_deg == pytest.approx(math.degrees(math.atan2(-5, -2)) % 360)
    assert refl.aod_zen_deg == pytest.approx(math.degrees(math.atan2(math.hypot(5, 2), 0.25)))
    assert refl.aoa_zen_deg == pytest.approx(math.degrees(math.atan2(math.hypot(5, 2), -0.25)))


def test_second_order_paths_between_parallel_walls_have_image_lengths() -> None:
    length_y = 8.0
    walls = Surfaces.of([((-100.0, 0.0), (100.0, 0.0), 0.2, "brick"),
                         ((-100.0, length_y), (100.0, length_y), 0.2, "brick")])
    a, b = 2.0, 5.5
    tx = Transmitter(position_m=(0.0, a, 1.0), power_dbm=25.0, frequency_hz=F)
    rx = np.array([6.0, b, 1.5])
    paths = {p.surfaces: p for p in trace_paths(walls, tx, rx, reflections=2)}
    assert set(paths) == {(), (0,), (1,), (0, 1), (1, 0)}
    images_y = {(): a, (0,): -a, (1,): 2 * length_y - a, (0, 1): 2 * length_y + a,
                (1, 0): a - 2 * length_y}
    for seq, y_img in images_y.items():
        expected = math.dist((6.0, b, 1.5), (0.0, y_img, 1.0))
        assert paths[seq].length_m == pytest.approx(expected, rel=1e-12), seq
    # Specular: equal angles on both sides of each reflection point.
    p = paths[(0, 1)]
    chain = [np.array(tx.position_m), *p.points_m, rx]
    for k in (1, 2):
        n = np.array([0.0, 1.0, 0.0])
        u_in = chain[k] - chain[k - 1]
        u_out = chain[k + 1] - chain[k]
        assert abs(u_in @ n) / np.linalg.norm(u_in) == pytest.approx(
            abs(u_out @ n) / np.linalg.norm(u_out))


def test_a_short_wall_reflects_only_where_its_specular_point_lies_on_it() -> None:
    walls = Surfaces.of([((4.0, 0.0), (6.0, 0.0), 0.2, "concrete")])
    tx = Transmitter(position_m=(0.0, 2.0, 1.0), power_dbm=25.0, frequency_hz=F)
    on = trace_paths(walls, tx, [[10.0, 2.0, 1.0]], reflections=1)   # specular at x = 5
    off = trace_paths(walls, tx, [[20.0, 2.0, 1.0]], reflections=1)  # at x = 10
    assert [p.surfaces for p in on] == [(), (0,)]
    assert [p.surfaces for p in off] == [()]


def test_directional_receiver_reads_highest_pointed_at_the_transmitter() -> None:
    m = small_mission(
        floorplan={"size_m": (30.0, 30.0)}, victim={"position": (15.0, 15.0)},
        uav={"receiver": {"antenna": {"pattern": "directional"}}}, radio={"reflections": 2})
    scene = RadioScene(m)
    grid = SearchGrid(m)
    c = grid.spec.centers().reshape(-1, 2)[grid.free.reshape(-1)]
    pts = np.column_stack([c, np.full(len(c), 1.5)])
    rel = np.array([15.0, 15.0]) - c
    dist = np.linalg.norm(rel, axis=1)
    bearing = np.degrees(np.arctan2(rel[:, 0], rel[:, 1])) % 360
    off = (bearing + 22.5) % 45 - 22.5
    keep = (dist > 3) & (np.abs(off) < 15)  # clear of the 22.5 degree ties
    rss = scene.rss_dbm(pts[keep], np.broadcast_to(HEADINGS_DEG, (int(keep.sum()), 8)))
    best = np.argmax(rss, axis=1)
    nearest = np.round(bearing[keep] / 45).astype(int) % 8
    assert keep.sum() > 300
    np.testing.assert_array_equal(best, nearest)
    # Pointing away costs about the front-to-back ratio in line of sight.
    back = (nearest + 4) % 8
    margin = rss[np.arange(len(best)), nearest] - rss[np.arange(len(best)), back]
    assert np.median(margin) > 15


def test_victim_antenna_pattern_shapes_the_field() -> None:
    m = small_mission(victim={"antenna": {"pattern": "directional", "boresight_deg": 90.0}})
    scene = RadioScene(m)
    east = scene.rss_dbm([[18.0, 11.0, 1.0]], 0.0)[0]
    west = scene.rss_dbm([[10.0, 11.0, 1.0]], 0.0)[0]
    assert east == pytest.approx(25 - float(fspl_db(4.0, F)), abs=1e-9)
    assert west == pytest.approx(25 - float(fspl_db(4.0, F)) - 30.0, abs=1e-9)


def test_5ghz_reads_lower_than_2_4ghz_through_the_same_walls(paper_mission) -> None:  # type: ignore[no-untyped-def]
    geo = FloorPlanGeometry(paper_mission.floorplan)
    grid = SearchGrid(paper_mission, geo)
    c = grid.spec.centers().reshape(-1, 2)[grid.free.reshape(-1)]
    pts = np.column_stack([c, np.full(len(c), paper_mission.uav.altitude_m)])
    head = np.broadcast_to(HEADINGS_DEG, (len(pts), 8))
    lo = RadioScene(paper_mission).rss_dbm(pts, head).max(axis=1)
    hi = RadioScene(paper_mission.with_changes(victim={"frequency_hz": 5e9})).rss_dbm(
        pts, head).max(axis=1)
    assert np.all(hi < lo)
    # Behind walls the gap exceeds the 6.4 dB of free space.
    fs_gap = float(fspl_db(1.0, 5e9) - fspl_db(1.0, 2.4e9))
    assert np.median(lo - hi) > fs_gap + 1.0


# ---- invariants -------------------------------------------------------------------------

_PLAN = small_mission(
    floorplan={"size_m": (23.7, 17.3), "walls": (
        {"from": (8.13, 0.0), "to": (8.13, 11.41), "thickness_m": 0.2, "material": "brick"},
        {"from": (8.13, 11.41), "to": (19.07, 11.41), "thickness_m": 0.2,
         "material": "concrete"},
        {"from": (14.9, 3.3), "to": (23.7, 3.3), "thickness_m": 0.1,
         "material": "plasterboard"})},
    victim={"position": (3.3, 4.4)}, radio={"reflections": 2})
_GEO = FloorPlanGeometry(_PLAN.floorplan)
_SURF = Surfaces.from_mission(_PLAN, _GEO)
_coord = st.tuples(st.floats(0.5, 23.2), st.floats(0.5, 16.8), st.floats(0.2, 2.8))


@settings(max_examples=60, deadline=None)
@given(a=_coord, b=_coord)
def test_reciprocity_with_omni_antennas(a: tuple[float, float, float],
                                        b: tuple[float, float, float]) -> None:
    assume(_GEO.clearance(a[:2]) > 0.3 and _GEO.clearance(b[:2]) > 0.3)
    assume(math.dist(a, b) > 0.5)
    fwd = Propagator(_SURF, Transmitter(a, 0.0, F), OMNI, reflections=2).gain([b], 0.0)
    rev = Propagator(_SURF, Transmitter(b, 0.0, F), OMNI, reflections=2).gain([a], 0.0)
    assert 10 * math.log10(fwd[0, 0]) == pytest.approx(10 * math.log10(rev[0, 0]), abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(az=st.floats(0, 2 * math.pi), d1=st.floats(0.2, 200), d2=st.floats(0.2, 200),
       dz=st.floats(-2, 2))
def test_free_space_decays_monotonically_with_distance(az: float, d1: float, d2: float,
                                                       dz: float) -> None:
    assume(abs(d1 - d2) > 1e-6)
    u = np.array([math.sin(az), math.cos(az), 0.0])
    tx = np.array(TX.position_m)
    prop = Propagator(Surfaces.of([]), TX, OMNI, reflections=0)
    near, far = sorted((d1, d2))
    pts = np.array([tx + u * near + [0, 0, dz], tx + u * far + [0, 0, dz]])
    rss = prop.rss_dbm(pts, 0.0)[:, 0]
    assert rss[0] > rss[1]


@settings(max_examples=60, deadline=None)
@given(p=_coord)
def test_walls_never_add_power_to_the_direct_path(p: tuple[float, float, float]) -> None:
    assume(_GEO.clearance(p[:2]) > 0.3)
    tx = Transmitter((3.3, 4.4, 1.0), 25.0, F)
    with_walls = Propagator(_SURF, tx, OMNI, reflections=0).rss_dbm([p], 0.0)[0, 0]
    free = Propagator(Surfaces.of([]), tx, OMNI, reflections=0).rss_dbm([p], 0.0)[0, 0]
    assert with_walls <= free + 1e-9


def test_a_doorway_is_a_gap_and_walls_end_where_they_end() -> None:
    """Wall x = 10 with a 1.2 m door at y = 8; a short wall from (16, 10) to (16, 12)."""
    m = small_mission(floorplan={
        "size_m": (20.0, 16.0),
        "walls": ({"from": (10.0, 0.0), "to": (10.0, 16.0), "thickness_m": 0.2,
                   "material": "concrete"},
                  {"from": (16.0, 10.0), "to": (16.0, 12.0), "thickness_m": 0.2,
                   "material": "brick"}),
        "openings": ({"kind": "door", "center": (10.0, 8.0), "width_m": 1.2},)},
        victim={"position": (14.0, 8.0)})
    scene = RadioScene(m)
    tx = np.array([14.0, 8.0, 1.0])
    through_door = np.array([[6.0, 8.0, 1.5], [2.0, 8.5, 1.0]])
    beside_short_wall = np.array([[18.0, 9.5, 1.5], [17.0, 15.0, 1.5]])
    for pts in (through_door, beside_short_wall):
        d = np.linalg.norm(pts - tx, axis=1)
        np.testing.assert_allclose(scene.rss_dbm(pts, 0.0), friis_dbm(d), atol=1e-9)
    for behind, material, thickness in (((6.0, 3.0, 1.5), "concrete", 0.2),
                                        ((18.0, 14.0, 1.5), "brick", 0.2)):
        delta = np.array(behind) - tx
        angle = math.degrees(math.acos(abs(delta[0]) / np.linalg.norm(delta)))
        expected = friis_dbm(np.linalg.norm(delta)) - slab_transmission_loss_db(
            material, thickness, F, angle)
        assert scene.rss_dbm([behind], 0.0)[0] == pytest.approx(float(expected), abs=0.01)


def test_regression_floor_reflection_on_a_wall_line_pays_the_wall() -> None:
    """A floor reflection point exactly under a wall's centre line used to skip its loss."""
    walls = Surfaces.of([((10.0, -50.0), (10.0, 50.0), 0.2, "concrete")], floor=True)
    tx = Transmitter(position_m=(14.0, 5.0, 1.0), power_dbm=25.0, frequency_hz=F)
    prop = Propagator(walls, tx, OMNI, reflections=1)

    def floor_path_db(x: float) -> float:
        (p,) = [p for p in prop.trace([x, 5.0, 1.5]) if p.surfaces == (1,)]
        return 10 * math.log10(p.power_gain)

    at = floor_path_db(4.0)  # the floor reflection point is (10, 5, 0), on the wall's line
    np.testing.assert_allclose([floor_path_db(3.99), floor_path_db(4.01)], [at, at], atol=0.1)


def test_regression_a_ray_through_a_room_corner_is_not_counted_twice_or_leaked() -> None:
    """Walls meeting at (30, 75); the victim's ray to cells on x - y = -45 passes the corner."""
    corner = Surfaces.of([((30.0, 75.0), (50.0, 75.0), 0.2, "concrete"),
                          ((30.0, 75.0), (30.0, 100.0), 0.2, "concrete")])
    tx = Transmitter(position_m=(45.0, 90.0, 1.5), power_dbm=25.0, frequency_hz=F)
    prop = Propagator(corner, tx, OMNI, reflections=0)
    exact = prop.rss_dbm([[10.0, 55.0, 1.5]], 0.0)[0, 0]
    beside = prop.rss_dbm([[10.0, 55.001, 1.5], [10.001, 55.0, 1.5]], 0.0)[:, 0]
    np.testing.assert_allclose(beside, exact, atol=0.05)
    one_wall = friis_dbm(np.array(math.dist((45, 90), (10, 55)))) - slab_transmission_loss_db(
        "concrete", 0.2, F, 45.0)
    assert exact == pytest.approx(float(one_wall), abs=0.01)


def test_mission_combine_option_selects_the_coherent_sum() -> None:
    m = small_mission(radio={"reflections": 2, "combine": "coherent"})
    pts = np.column_stack([np.linspace(2, 18, 200), np.full(200, 4.0), np.full(200, 1.5)])
    coherent = RadioScene(m).rss_dbm(pts, 0.0)
    incoherent = RadioScene(m.with_changes(radio={"combine": "incoherent"})).rss_dbm(pts, 0.0)
    # Interference: deep fades and gains around the power sum, the same mean power.
    diff = coherent - incoherent
    assert diff.min() < -6 and diff.max() > 2
    assert abs(10 * np.log10(np.mean(10 ** (diff / 10)))) < 1.5


def test_live_call_at_one_exact_pose_is_fast(paper_mission) -> None:  # type: ignore[no-untyped-def]
    import time

    scene = RadioScene(paper_mission)
    rng = np.random.default_rng(0)
    pose = np.array([[20.3, 7.9, 1.5]])
    scene.rss_dbm(pose, 10.0, rng=rng)
    times = []
    for _ in range(50):
        t0 = time.perf_counter()
        scene.rss_dbm(pose, 10.0, rng=rng)
        times.append(time.perf_counter() - t0)
    assert float(np.median(times)) < 5e-3
