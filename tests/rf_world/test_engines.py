"""The engine option: errors without the extra, the Sionna scene's slabs, the grid truth's
interpolation and the cache keys. None of these needs Sionna RT itself."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rf_support import MISSIONS, small_mission

import rf_world.engines as engines
from rf_world.cli import main
from rf_world.engines.grid_truth import interpolate_dbm
from rf_world.engines.sionna_scene import slab_groups
from rf_world.errors import EngineError
from rf_world.geometry import FloorPlanGeometry
from rf_world.maps import cache_path, compute_map
from rf_world.mission import load_mission


@pytest.fixture
def no_sionna(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any) -> Any:
        return None if name.split(".")[0] == "sionna" else real(name, *args)

    monkeypatch.setattr(engines.importlib.util, "find_spec", find_spec)


def test_sionna_without_the_extra_says_how_to_install(no_sionna: None) -> None:
    with pytest.raises(EngineError) as err:
        engines.check_engine("sionna")
    assert "pip install 'uav-rf-sar[sionna]'" in str(err.value)
    assert "libllvm19" in str(err.value)
    assert not engines.sionna_available()
    with pytest.raises(EngineError, match="unknown"):
        engines.check_engine("ray-magic")


@pytest.mark.parametrize("command", ["map", "serve"])
def test_engine_flag_without_the_extra_exits_2(no_sionna: None, tmp_path: Path, command: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(small_mission().model_dump(mode="json", by_alias=True)))
    extra = ["--out", str(tmp_path / "o")] if command == "map" else []
    assert main([command, str(path), "--engine", "sionna", *extra]) == 2
    out = capsys.readouterr()
    assert "pip install 'uav-rf-sar[sionna]'" in out.err + out.out
    assert not (tmp_path / "o").exists()  # nothing was computed


def test_every_wall_piece_is_one_quad_with_its_slab() -> None:
    m = load_mission(MISSIONS / "floorplan1.yaml")
    groups = slab_groups(m)
    panels = FloorPlanGeometry(m.floorplan).panels()
    walls = [g for g in groups if g.name.startswith("wall-")]
    assert sum(len(g.quads) for g in walls) == len(panels)  # doors are gaps, panes are quads
    glass = [g for g in walls if g.material == "glass"]
    assert glass and all(g.thickness_m == pytest.approx(0.006) for g in glass)
    h = m.floorplan.wall_height_m
    for g in walls:
        assert g.quads.shape[1:] == (4, 3)
        z = g.quads[:, :, 2]
        np.testing.assert_array_equal(z[:, :2], 0.0)
        np.testing.assert_array_equal(z[:, 2:], h)
        # planar and vertical: the top edge is the bottom edge lifted
        np.testing.assert_allclose(g.quads[:, 3, :2], g.quads[:, 0, :2])
        np.testing.assert_allclose(g.quads[:, 2, :2], g.quads[:, 1, :2])
    names = [g.name for g in groups]
    assert names[-2:] == ["floor", "ceiling"]
    assert groups[-1].quads[0, :, 2].tolist() == [h] * 4


def test_grid_truth_is_exact_on_cell_centres_and_bilinear_in_power() -> None:
    x = np.arange(5.0)
    y = np.arange(4.0) + 10.0
    rng = np.random.default_rng(3)
    layers = rng.uniform(-80, -40, size=(8, 4, 5))
    xx, yy = np.meshgrid(x, y)
    for h in range(8):
        got = interpolate_dbm(layers, x, y, np.column_stack([xx.ravel(), yy.ravel()]), h * 45.0)
        np.testing.assert_allclose(got, layers[h].ravel(), atol=1e-9)
    # Half way between two cells and two headings: the mean power of the four values.
    got = interpolate_dbm(layers, x, y, [[1.5, 12.0]], 22.5)[0]
    lin = 10 ** (layers / 10)
    want = 10 * np.log10((lin[0, 2, 1] + lin[0, 2, 2] + lin[1, 2, 1] + lin[1, 2, 2]) / 4)
    assert got == pytest.approx(want)
    # Headings wrap (337.5 deg lies between NW and N); points off the grid take the edge.
    wrap = interpolate_dbm(layers, x, y, [[0.0, 10.0]], 337.5)[0]
    assert wrap == pytest.approx(10 * np.log10((lin[7, 0, 0] + lin[0, 0, 0]) / 2))
    off = interpolate_dbm(layers, x, y, [[-3.0, 30.0]], 90.0)[0]
    assert off == pytest.approx(layers[2, 3, 0])
    omni = interpolate_dbm(layers[:1], x, y, [[2.0, 11.0]], 123.0)[0]
    assert omni == pytest.approx(layers[0, 1, 2])


def test_cache_keys_hold_the_engine_and_its_settings(tmp_path: Path) -> None:
    m = small_mission()
    fast = cache_path(m, tmp_path)
    assert fast.name == f"{m.name}-{m.sha256[:20]}-{fast.name.split('-', 3)[-1]}"
    assert "sionna" not in fast.name
    meta = compute_map(m).meta
    assert meta["engine"] == "fast" and "engine_key" not in meta
    pytest.importorskip("sionna.rt")
    from rf_world.engines.sionna_engine import SionnaSettings

    a = cache_path(m, tmp_path, engine="sionna", engine_settings=SionnaSettings())
    b = cache_path(m, tmp_path, engine="sionna", engine_settings=SionnaSettings(rays=10**6))
    assert len({fast, a, b}) == 3 and "-sionna-" in a.name
