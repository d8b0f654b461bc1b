"""A small plan for the unknown-victim tests: 14 m x 10 m, one wall with a door, a closed room.

The wall on x = 7 runs the plan's height with a 1.2 m door at (7, 5); the closed room in the
north-east corner (x > 10, y > 6) has no door, so its cells are unreachable from the start
(2, 2). Omni antennas (one map layer) keep the maps small and quick.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from rf_world.mission import Mission, load_mission


def plan_dict(**search: Any) -> dict[str, Any]:
    return {
        "name": "doorplan",
        "floorplan": {
            "size_m": [14, 10],
            "walls": [
                {"from": [7, 0], "to": [7, 10], "thickness_m": 0.2, "material": "concrete"},
                {"from": [10, 6], "to": [10, 10], "thickness_m": 0.2, "material": "concrete"},
                {"from": [10, 6], "to": [14, 6], "thickness_m": 0.2, "material": "concrete"},
            ],
            "openings": [{"kind": "door", "center": [7, 5], "width_m": 1.2}],
        },
        "victim": {"position": [12, 2], "antenna": {"pattern": "omni"}},
        "uav": {"start": [2, 2], "receiver": {"antenna": {"pattern": "omni"}}},
        "search": {"max_steps": 80, **search},
    }


def write_plan(directory: Path, **search: Any) -> Path:
    path = directory / "doorplan.yaml"
    path.write_text(yaml.safe_dump(plan_dict(**search)), encoding="utf-8")
    return path


def door_mission(directory: Path) -> Mission:
    return load_mission(write_plan(directory))
