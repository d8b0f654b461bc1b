"""Mission loading: the paper plans parse; every kind of bad input names file, key and value."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rf_world.errors import MissionError
from rf_world.mission import load_mission, parse_mission

MISSIONS = sorted(Path(__file__).resolve().parents[2].joinpath("missions").glob("*.yaml"))


def _base() -> dict:
    return yaml.safe_load(MISSIONS[0].read_text())


def _write(tmp_path: Path, data: dict, text: str | None = None) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(text if text is not None else yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_paper_missions_parse(path: Path) -> None:
    m = load_mission(path)
    assert m.name == path.stem
    assert m.victim.frequency_hz == 2.4e9  # YAML "2.4e9" is a number, not a string
    assert len(m.sha256) == 64


def test_paper_plans_match_table_one() -> None:
    fp1 = load_mission(MISSIONS[0]).floorplan
    fp2 = load_mission(MISSIONS[1]).floorplan
    assert fp1.size_m == (50, 100) and len(fp1.walls) == 7
    assert [o.kind for o in fp1.openings].count("door") == 1
    assert [o.kind for o in fp1.openings].count("window") == 2
    assert fp2.size_m == (63, 43) and len(fp2.walls) == 10
    assert [o.kind for o in fp2.openings] == ["door"]


def test_hash_is_of_the_parsed_form(tmp_path: Path) -> None:
    m2 = load_mission(MISSIONS[0])
    # The same mission written differently (no comments, defaults spelled out) hashes the same.
    m1 = parse_mission(m2.model_dump(by_alias=True), source="<dump>")
    assert m1.sha256 == m2.sha256
    m3 = m2.with_changes(victim={"frequency_hz": 5e9})
    assert m3.sha256 != m2.sha256 and m3.victim.frequency_hz == 5e9


@pytest.mark.parametrize(
    ("mutate", "key", "needle"),
    [
        (lambda d: d.update(colour="red"), "colour", "unknown key"),
        (lambda d: d["uav"].update(sped_mps=2), "uav.sped_mps", "unknown key"),
        (lambda d: d["uav"].update(speed_mps="fast"), "uav.speed_mps", "number"),
        (lambda d: d["uav"].update(speed_mps=-1), "uav.speed_mps", "greater than 0"),
        (lambda d: d["floorplan"].update(size_m=[0, 10]), "floorplan.size_m[0]", "greater than 0"),
        (lambda d: d["floorplan"]["walls"][0].update(thickness_m=0),
         "floorplan.walls[0].thickness_m", "greater than 0"),
        (lambda d: d["uav"].update(altitude_m=3.5), "uav.altitude_m", "below the ceiling"),
        (lambda d: d["floorplan"]["walls"][0].update(material="cheese"),
         "floorplan.walls[0].material", "concrete"),
        (lambda d: d["floorplan"]["walls"][0].update(to=[80, 75]), "floorplan.walls[0].to",
         "outside the plan"),
        (lambda d: d["floorplan"]["openings"][0].update(center=[10, 10]),
         "floorplan.openings[0].center", "not on any wall"),
        (lambda d: d["victim"].update(position=[40, 75]), "victim.position", "inside a wall"),
        (lambda d: d["uav"].update(start=[30, 50]), "uav.start", "inside a wall"),
        (lambda d: d["uav"].update(start=[25, 500]), "uav.start", "outside the plan"),
        (lambda d: d["radio"].update(fading="sometimes"), "radio.fading", "rician"),
        (lambda d: d["training"].update(episodes=1.5), "training.episodes", "integer"),
        (lambda d: d["search"].update(max_steps=True), "search.max_steps", "integer"),
    ],
)
def test_bad_input_names_file_key_and_value(tmp_path: Path, mutate, key: str, needle: str) -> None:
    data = _base()
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    err = info.value
    assert err.source == str(path)
    assert err.key == key
    assert needle in str(err)
    assert str(path) in str(err) and key in str(err)


def test_unreadable_and_invalid_yaml(tmp_path: Path) -> None:
    with pytest.raises(MissionError, match="cannot read"):
        load_mission(tmp_path / "missing.yaml")
    with pytest.raises(MissionError, match="not valid YAML"):
        load_mission(_write(tmp_path, {}, text="name: [unclosed"))
    with pytest.raises(MissionError, match="mapping"):
        load_mission(_write(tmp_path, {}, text="- just\n- a list\n"))


def test_missing_section_is_named(tmp_path: Path) -> None:
    data = _base()
    del data["victim"]
    with pytest.raises(MissionError) as info:
        load_mission(_write(tmp_path, data))
    assert info.value.key == "victim" and "required" in info.value.problem.lower()


def test_cli_exits_2_on_bad_mission(tmp_path: Path) -> None:
    data = _base()
    data["uav"]["speed_mps"] = "fast"
    path = _write(tmp_path, data)
    proc = subprocess.run([sys.executable, "-m", "rf_world.cli", "map", str(path),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert "uav.speed_mps" in proc.stderr and str(path) in proc.stderr
