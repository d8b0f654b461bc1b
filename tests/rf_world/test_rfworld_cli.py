"""The `rf-world` command line: map outputs, exit status 2 on bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from rf_world.cli import main
from rf_world.maps import load_map

ROOM = {
    "name": "cli-room",
    "floorplan": {"size_m": [12, 10], "walls": [{"from": [6, 0], "to": [6, 7]}]},
    "victim": {"position": [9, 5], "antenna": {"pattern": "directional", "boresight_deg": 270}},
    "uav": {"start": [2, 2]},
}


def _write(tmp_path: Path, data: dict) -> Path:  # type: ignore[type-arg]
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_map_writes_npz_and_heat_maps(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("SAR_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert main(["map", str(_write(tmp_path, ROOM)), "--out", str(out), "--no-progress"]) == 0
    names = {p.name for p in out.iterdir()}
    assert "cli-room.npz" in names
    for f in ("2.4", "5"):
        for rx in ("omni", "directional"):
            assert f"cli-room-{f}ghz-{rx}.png" in names
            assert f"cli-room-{f}ghz-{rx}.npz" in names
    main_map = load_map(out / "cli-room.npz")
    assert main_map.rss_dbm.shape[0] == 8
    assert load_map(out / "cli-room-5ghz-omni.npz").rss_dbm.shape[0] == 1
    assert load_map(out / "cli-room-5ghz-omni.npz").meta["frequency_hz"] == 5e9
    np.testing.assert_array_equal(load_map(out / "cli-room-2.4ghz-directional.npz").rss_dbm,
                                  main_map.rss_dbm)
    assert str(out / "cli-room.npz") in capsys.readouterr().out
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 4  # the mission is one variant


@pytest.mark.parametrize("bad", [
    {**ROOM, "victim": {"position": [9, 5], "tx_power": 25}},        # unknown key
    {**ROOM, "victim": {"position": [6, 3]}},                         # inside a wall
    {**ROOM, "floorplan": {"size_m": [12, -10]}},                      # non-positive size
])
def test_bad_mission_exits_2_with_a_message(tmp_path: Path, bad: dict,  # type: ignore[type-arg]
                                            capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, bad)
    assert main(["map", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rf-world: ") and str(path) in err
    assert not (tmp_path / "o").exists()


def test_console_script_exit_status(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    proc = subprocess.run([sys.executable, "-m", "rf_world.cli", "map", str(missing)],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"rf-world: {missing}")
    usage = subprocess.run([sys.executable, "-m", "rf_world.cli"], capture_output=True,
                           text=True, timeout=60, check=False)
    assert usage.returncode == 2 and "map" in usage.stderr
