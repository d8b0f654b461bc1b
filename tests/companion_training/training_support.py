"""Small plans and synthetic RSS fields for the training and evaluation tests.

`wall_plan` is the hand-checked plan: 10 m x 6 m, start (1, 1), victim (5, 1), and a wall on
x = 3 from the floor edge up to y = 4, so the drone must go over its end. Cells are x = 1..9,
y = 1..5. The only found cell is the victim's; the synthetic field falls 3 dB per metre and 20
dB behind the wall, so greedy RSS ascent gets stuck against it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from companion.training.world import SimWorld
from rf_world.grid import HEADINGS_DEG, SearchGrid
from rf_world.mission import Mission, parse_mission


def plan_dict(walls: list[dict[str, Any]] | None = None, victim: tuple[float, float] = (5, 1),
              start: tuple[float, float] = (1, 1), rx: str = "omni",
              size: tuple[float, float] = (10, 6), **training: Any) -> dict[str, Any]:
    return {
        "name": "tiny",
        "floorplan": {"size_m": list(size), "walls": walls or []},
        "victim": {"position": list(victim), "antenna": {"pattern": "omni"}},
        "uav": {"start": list(start), "receiver": {"antenna": {"pattern": rx}}},
        "search": {"max_steps": 60},
        "training": {"episodes": 300, "epsilon": {"start": 1.0, "end": 0.05,
                                                   "decay_episodes": 200}, **training},
    }


WALL = {"from": [3, 0], "to": [3, 4], "thickness_m": 0.2, "material": "concrete"}


def _tuplify(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _tuplify(x) for k, x in v.items()}
    if isinstance(v, list):
        return tuple(_tuplify(x) for x in v)
    return v


def make_mission(**kw: Any) -> Mission:
    return parse_mission(_tuplify(plan_dict(**kw)), source="<test>")


@dataclass(frozen=True)
class FakeMap:
    """An RssMap-like synthetic field (the attributes training and evaluation read)."""

    rss_dbm: np.ndarray
    found: np.ndarray
    threshold_dbm: float
    free: np.ndarray


def synthetic_map(mission: Mission, behind_wall_db: float = 20.0) -> FakeMap:
    """-10 dBm at the victim, -3 dB per metre, -20 dB for cells with x < 3 (behind the wall),
    and for a directional receiver up to -12 dB off the bearing to the victim."""
    grid = SearchGrid(mission)
    c = grid.spec.centers()
    v = np.array(mission.victim.position)
    d = np.linalg.norm(c - v, axis=-1)
    base = -10.0 - 3.0 * d - np.where(c[..., 0] < 3, behind_wall_db, 0.0)
    if mission.uav.receiver.antenna.pattern == "omni":
        rss = base[None]
    else:
        bearing = np.degrees(np.arctan2(v[0] - c[..., 0], v[1] - c[..., 1]))
        off = (bearing[None] - HEADINGS_DEG[:, None, None] + 180.0) % 360.0 - 180.0
        off = np.where(d[None] < 1e-9, 0.0, off)  # right above the victim: every heading
        rss = base[None] - 6.0 * (1.0 - np.cos(np.radians(off)))
    rss = rss.astype(np.float32)
    thr = -10.5
    found = (rss.max(axis=0) >= thr) & grid.free
    return FakeMap(rss_dbm=rss, found=found, threshold_dbm=thr, free=grid.free)


@pytest.fixture
def wall_mission() -> Mission:
    return make_mission(walls=[WALL])


@pytest.fixture
def wall_world(wall_mission: Mission) -> SimWorld:
    return SimWorld.build(wall_mission, synthetic_map(wall_mission))


@pytest.fixture
def directional_world() -> SimWorld:
    m = make_mission(walls=[WALL], rx="directional")
    return SimWorld.build(m, synthetic_map(m))


HAND_SHORTEST_M = 8.0 + 2.0 * math.sqrt(2.0)  # (1,1) -> (2,5) -> (3,5) -> (4,5) -> (5,1)


@pytest.fixture
def mission_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The wall plan as a YAML file, with the RSS map cache in tmp_path."""
    monkeypatch.setenv("SAR_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(plan_dict(walls=[WALL], victim=(6, 2))), encoding="utf-8")
    return path
