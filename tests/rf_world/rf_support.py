"""Builders shared by the rf_world tests: small missions and the paper plans' paths."""

from __future__ import annotations

from typing import Any

from testkit import REPO

from rf_world.mission import Mission, parse_mission

MISSIONS = REPO / "missions"
PAPER_PLANS = ("floorplan1", "floorplan2")


def small_mission(**sections: Any) -> Mission:
    """A 20 m x 16 m empty room, omni antennas, no reflections; sections override (tuples!)."""
    base: dict[str, Any] = {
        "name": "test-room",
        "floorplan": {"size_m": (20.0, 16.0), "wall_height_m": 3.0},
        "victim": {"position": (14.0, 11.0), "height_m": 1.0, "tx_power_dbm": 25.0,
                   "frequency_hz": 2.4e9, "antenna": {"pattern": "omni"}},
        "uav": {"start": (3.0, 3.0), "altitude_m": 1.5,
                "receiver": {"antenna": {"pattern": "omni"}}},
        "radio": {"reflections": 0},
    }
    mission = parse_mission(base, source="<test>")
    return mission.with_changes(**sections) if sections else mission
