"""RSS maps: schema, closed form, cache, files, and the paper plans' found regions."""

from __future__ import annotations

import json
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from rf_support import MISSIONS, small_mission

from rf_world.errors import MapError
from rf_world.geometry import FloorPlanGeometry
from rf_world.grid import SearchGrid
from rf_world.maps import RssMap, cache_path, compute_map, load_map, map_for, plot_heatmap, save_map
from rf_world.mission import Mission
from rf_world.radio import RadioScene, fspl_db
from rf_world.radio.freespace import found_threshold_dbm


def test_found_threshold_is_derived_from_free_space() -> None:
    assert found_threshold_dbm(25, 2.4e9, 2.0) == pytest.approx(-21.07, abs=0.01)
    assert found_threshold_dbm(25, 5e9, 2.0) == pytest.approx(-27.45, abs=0.01)
    assert found_threshold_dbm(20, 2.4e9, 4.0) == pytest.approx(20 - float(fspl_db(4, 2.4e9)))


def test_map_schema_directional_and_omni() -> None:
    m = small_mission(uav={"receiver": {"antenna": {"pattern": "directional"}}})
    grid = SearchGrid(m)
    d = compute_map(m)
    assert d.rss_dbm.dtype == np.float32
    assert d.rss_dbm.shape == (8, grid.spec.ny, grid.spec.nx)
    np.testing.assert_array_equal(d.x_m, grid.spec.x_m)
    np.testing.assert_array_equal(d.y_m, grid.spec.y_m)
    np.testing.assert_array_equal(d.free, grid.free)
    np.testing.assert_array_equal(d.found, (d.rss_dbm.max(axis=0) >= d.threshold_dbm) & d.free)
    assert d.meta["mission"] == m.name and d.meta["mission_sha256"] == m.sha256
    assert d.meta["heading_names"] == ["N", "NE", "E", "SE", "S", "SW", "W", "NW"]
    assert d.meta["rx_antenna"] == "directional"
    o = compute_map(m.with_changes(uav={"receiver": {"antenna": {"pattern": "omni"}}}))
    assert o.rss_dbm.shape == (1, grid.spec.ny, grid.spec.nx)
    assert o.meta["rx_antenna"] == "omni"


def test_map_cells_equal_friis_in_an_empty_room() -> None:
    m = small_mission()
    r = compute_map(m)
    xx, yy = np.meshgrid(r.x_m, r.y_m)
    d = np.sqrt((xx - 14.0) ** 2 + (yy - 11.0) ** 2 + 0.5 ** 2)
    np.testing.assert_allclose(r.rss_dbm[0], 25.0 - fspl_db(d, 2.4e9), atol=0.01)
    # Found exactly within the found radius (horizontal distance: the ring rule's circle).
    horizontal = np.hypot(xx - 14.0, yy - 11.0)
    np.testing.assert_array_equal(r.found, (horizontal <= 2.0 + 1e-4) & r.free)


def test_map_holds_the_missions_shadowing_field() -> None:
    m = small_mission(radio={"shadowing": {"sigma_db": 5.0, "corr_m": 3.0}, "seed": 11})
    plain = compute_map(m.with_changes(radio={"shadowing": {"sigma_db": 0.0}}))
    shadowed = compute_map(m)
    xx, yy = np.meshgrid(shadowed.x_m, shadowed.y_m)
    sh = RadioScene(m).shadowing_db(np.column_stack([xx.ravel(), yy.ravel()]))
    np.testing.assert_allclose(shadowed.rss_dbm[0] - plain.rss_dbm[0], sh.reshape(xx.shape),
                               atol=1e-3)
    assert 2.0 < np.std(sh) < 8.0
    # The live receiver with an rng sees the same field (no fading, no noise configured).
    pts = np.array([[7.0, 6.0, 1.5]])
    live = RadioScene(m).rss_dbm(pts, 0.0, rng=np.random.default_rng(0))
    iy, ix = SearchGrid(m).spec.cell_of(7.0, 6.0)
    assert live[0] == pytest.approx(float(shadowed.rss_dbm[0, iy, ix]), abs=1e-3)


def _assert_same(a: RssMap, b: RssMap) -> None:
    np.testing.assert_array_equal(a.rss_dbm, b.rss_dbm)
    np.testing.assert_array_equal(a.x_m, b.x_m)
    np.testing.assert_array_equal(a.y_m, b.y_m)
    np.testing.assert_array_equal(a.free, b.free)
    np.testing.assert_array_equal(a.found, b.found)
    assert a.threshold_dbm == b.threshold_dbm
    assert a.meta == b.meta


def test_npz_roundtrip_and_schema(tmp_path: Path) -> None:
    m = small_mission(uav={"receiver": {"antenna": {"pattern": "directional"}}})
    r = compute_map(m)
    path = save_map(r, tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as z:
        assert {"rss_dbm", "x_m", "y_m", "free", "found", "meta"} <= set(z.files)
        assert z["rss_dbm"].dtype == np.float32 and z["rss_dbm"].shape[0] == 8
        assert z["free"].dtype == bool and z["found"].dtype == bool
        meta = json.loads(str(z["meta"]))
    assert meta["mission"] == "test-room" and meta["mission_sha256"] == m.sha256
    assert meta["reflections"] == 0 and meta["frequency_hz"] == 2.4e9
    _assert_same(load_map(path), r)


def test_damaged_map_files_raise_map_error(tmp_path: Path) -> None:
    r = compute_map(small_mission())
    good = save_map(r, tmp_path / "good.npz")
    data = good.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "junk.npz").write_bytes(b"not a zip at all")
    with zipfile.ZipFile(tmp_path / "nometa.npz", "w") as zf, np.load(good) as z:
        for k in ("rss_dbm", "x_m", "y_m", "free", "found"):
            with zf.open(f"{k}.npy", "w") as fh:
                np.lib.format.write_array(fh, z[k])
    np.savez(tmp_path / "shape.npz", rss_dbm=r.rss_dbm[:, :-1], x_m=r.x_m, y_m=r.y_m,
             free=r.free, found=r.found, threshold_dbm=r.threshold_dbm,
             meta=np.array(json.dumps(r.meta)))
    for name in ("cut", "junk", "nometa", "shape", "absent"):
        with pytest.raises(MapError):
            load_map(tmp_path / f"{name}.npz")


def test_map_cache_hit_is_fast_and_identical(tmp_path: Path) -> None:
    m = small_mission(floorplan={"size_m": (40.0, 30.0)}, radio={"reflections": 2},
                      uav={"receiver": {"antenna": {"pattern": "directional"}}})
    t0 = time.perf_counter()
    first = map_for(m, tmp_path)
    t1 = time.perf_counter()
    second = map_for(m, tmp_path)
    t2 = time.perf_counter()
    assert len(list(tmp_path.glob("*.npz"))) == 1
    _assert_same(first, second)
    assert t2 - t1 < 0.1
    assert t2 - t1 < t1 - t0
    # Another mission (here: another frequency) is another entry.
    other = map_for(m.with_changes(victim={"frequency_hz": 5e9}), tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 2
    assert other.threshold_dbm < first.threshold_dbm
    # A damaged entry is recomputed, not fatal.
    entry = cache_path(m, tmp_path)
    entry.write_bytes(b"garbage")
    _assert_same(map_for(m, tmp_path), first)
    _assert_same(load_map(entry), first)


def test_heat_map_png(tmp_path: Path) -> None:
    m = small_mission(uav={"receiver": {"antenna": {"pattern": "directional"}}},
                      floorplan={"walls": ({"from": (10.0, 0.0), "to": (10.0, 16.0)},),
                                 "openings": ({"kind": "door", "center": (10.0, 8.0),
                                               "width_m": 1.0},
                                              {"kind": "window", "center": (10.0, 12.0),
                                               "width_m": 2.0})})
    r = compute_map(m)
    for heading in (None, "best", 3):
        out = plot_heatmap(m, r, tmp_path / f"h{heading}.png", heading=heading)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert out.stat().st_size > 10_000


# ---- the paper plans ------------------------------------------------------------------

def _crosses_a_panel(geo: FloorPlanGeometry, p: np.ndarray, q: np.ndarray) -> bool:
    """Whether segment p-q properly crosses a wall or window centre line (independent test)."""
    panels = geo.panels()
    for a, b in zip(panels.a, panels.b, strict=True):
        def side(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> float:
            return float((v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]))
        if side(a, b, p) * side(a, b, q) < 0 and side(p, q, a) * side(p, q, b) < 0:
            return True
    return False


def _variants(m: Mission) -> list[Mission]:
    return [m, m.with_changes(uav={"receiver": {"antenna": {"pattern": "omni"}}}),
            m.with_changes(victim={"frequency_hz": 5e9}),
            m.with_changes(victim={"antenna": {"pattern": "omni"}},
                           uav={"receiver": {"antenna": {"pattern": "omni"}}})]


def test_no_cell_behind_a_wall_counts_as_found(paper_mission: Mission) -> None:
    geo = FloorPlanGeometry(paper_mission.floorplan)
    victim = np.asarray(paper_mission.victim.position, float)
    for m in _variants(paper_mission):
        r = compute_map(m)
        best = r.best_dbm()  # NaN: no signal, below any threshold
        behind = 0
        for iy, ix in zip(*np.nonzero(r.free), strict=True):
            cell = np.array([r.x_m[ix], r.y_m[iy]])
            if _crosses_a_panel(geo, victim, cell):
                behind += 1
                assert not best[iy, ix] >= r.threshold_dbm, (m.name, cell)
        assert behind > r.free.sum() / 2  # most of the building is behind some wall


def test_found_region_is_near_the_victim_and_reachable(paper_mission: Mission) -> None:
    r = compute_map(paper_mission)
    grid = SearchGrid(paper_mission)
    assert r.found.any(), (
        f"{paper_mission.name}: empty found region; best RSS {r.rss_dbm.max():.2f} dBm "
        f"vs threshold {r.threshold_dbm:.2f} dBm")
    xx, yy = np.meshgrid(r.x_m, r.y_m)
    vx, vy = paper_mission.victim.position
    assert np.all(np.hypot(xx - vx, yy - vy)[r.found] <= paper_mission.search.found_radius_m)
    dist = grid.shortest_path_m(r.found)
    iy, ix = grid.spec.cell_of(*paper_mission.uav.start)
    assert np.isfinite(dist[iy, ix])
    # The straight line from the start is blocked: the shortest grid path is longer than the
    # obstacle-free octile distance to the nearest found cell.
    fy, fx = np.nonzero(r.found)
    dx, dy = np.abs(fx - ix), np.abs(fy - iy)
    octile = np.min(np.maximum(dx, dy) + (np.sqrt(2) - 1) * np.minimum(dx, dy))
    assert dist[iy, ix] > octile * grid.spec.spacing_m + 2.0


def _child_map_max(mission: Mission) -> float:
    return float(compute_map(mission).rss_dbm.max())


def test_regression_forked_workers_can_compute_maps() -> None:
    """numba's GNU OpenMP layer aborts forked children: maps must not need it by default."""
    import multiprocessing as mp

    m = small_mission(radio={"reflections": 1})
    expected = float(compute_map(m).rss_dbm.max())
    pool = mp.get_context("fork").Pool(1)
    try:
        got = pool.map_async(_child_map_max, [m]).get(timeout=120)
    finally:
        pool.terminate()
    assert got == [expected]


def test_parallel_kernel_matches_serial() -> None:
    """Run in a subprocess: once OpenMP has started, this process could not fork safely."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from rf_world.mission import load_mission\n"
        "from rf_world.maps import compute_map\n"
        f"m = load_mission({str(MISSIONS / 'floorplan2.yaml')!r})\n"
        "a = compute_map(m).rss_dbm\n"
        "b = compute_map(m, parallel=True).rss_dbm\n"
        "print(np.array_equal(a, b, equal_nan=True))\n")  # NaN: no signal, in both
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=True)
    assert proc.stdout.strip() == "True"
