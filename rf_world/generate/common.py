"""What every generated building shares: its description, the mission it becomes, its YAML.

A kind's `build(rng)` returns a `Building`: the labelled layout with its doors and windows, the
outer walls, the rule that gives each interior wall its material and thickness, the take-off
square and the regions a victim may be placed in. `mission_data` turns it into the mission
mapping (docs/DESIGN.md section 3), `mission_yaml` into the text written to disk: flow-style
lines in a fixed key order and number format, so the same building always gives the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rf_world.generate.layout import Layout, Region, WallSpec

__all__ = ["REFLECTIONS", "Building", "mission_data", "mission_yaml", "split_widths"]

# The radio and the search: a phone (omni) at 2.4 GHz, the drone's directional receiver
# (as missions/floorplan1.yaml). Reflections up to the order at which the fast engine agrees
# with Sionna RT on such buildings (docs/fidelity/generated): offices at 2, hospitals (long
# corridors of wards) at 4, racked warehouses (the signal reaches down the aisles by many
# bounces) at 6.
FREQUENCY_HZ = 2.4e9
TX_POWER_DBM = 25.0
VICTIM_HEIGHT_M = 1.0
WALL_HEIGHT_M = 3.0
ALTITUDE_M = 1.5
MAX_STEPS = 400
REFLECTIONS = {"office": 2, "hospital": 4, "warehouse": 6}


@dataclass(frozen=True)
class Building:
    """One drawn building, before the victim is placed."""

    kind: str
    layout: Layout
    outer: WallSpec
    spec: Callable[[Region, Region], WallSpec]
    start: tuple[int, int]  # take-off square (i, j): its centre is (i + 0.5, j + 0.5)
    victim_regions: frozenset[int]
    summary: str

    @property
    def size_m(self) -> tuple[int, int]:
        return (self.layout.width, self.layout.height)

    @property
    def start_m(self) -> tuple[float, float]:
        return (self.start[0] + 0.5, self.start[1] + 0.5)


def split_widths(rng: np.random.Generator, length: int, lo: int, hi: int, *,
                 big: tuple[int, int] | None = None, p_big: float = 0.0) -> list[int]:
    """Random widths (m, whole metres) of rooms side by side filling `length`, each >= `lo`
    (and <= `hi`, or within `big` with probability `p_big`). [] when `length` < `lo`."""
    out: list[int] = []
    left = length
    while left >= lo:
        if big is not None and rng.random() < p_big:
            w = int(rng.integers(big[0], big[1] + 1))
        else:
            w = int(rng.integers(lo, hi + 1))
        if left - w < lo:
            w = left
        out.append(w)
        left -= w
    if left and out:
        out[-1] += left
    return out


def mission_data(b: Building, *, name: str, victim: tuple[float, float],
                 radio_seed: int, more: tuple[tuple[float, float], ...] = ()) -> dict[str, Any]:
    """The mission mapping (tuples for sequences, as `rf_world.mission` parses them).

    `more`: further victims; with any, the mission has `victims:` `phone-1` (at `victim`),
    `phone-2`, ... instead of the one-victim `victim:`."""
    walls = tuple({"from": a, "to": c, "thickness_m": ws.thickness_m, "material": ws.material}
                  for a, c, ws in b.layout.walls(b.spec))
    openings = tuple({"kind": op.kind, "center": op.center, "width_m": op.width_m,
                      "material": op.material, "thickness_m": op.thickness_m}
                     for op in b.layout.openings)
    phone = {"height_m": VICTIM_HEIGHT_M, "tx_power_dbm": TX_POWER_DBM,
             "frequency_hz": FREQUENCY_HZ, "antenna": {"pattern": "omni"}}
    victims: dict[str, Any] = {"victim": {"position": victim, **phone}}
    if more:
        victims = {"victims": tuple({"id": f"phone-{i + 1}", "position": xy, **phone}
                                    for i, xy in enumerate((victim, *more)))}
    return {
        "name": name,
        "floorplan": {
            "size_m": (float(b.size_m[0]), float(b.size_m[1])),
            "wall_height_m": WALL_HEIGHT_M,
            "outer_walls": {"thickness_m": b.outer.thickness_m, "material": b.outer.material},
            "walls": walls,
            "openings": openings,
        },
        **victims,
        "uav": {"start": b.start_m, "altitude_m": ALTITUDE_M, "speed_mps": 1.0,
                "radius_m": 0.3, "receiver": {"antenna": {"pattern": "directional"}}},
        "grid": {"spacing_m": 1.0},
        "search": {"found_radius_m": 2.0, "max_steps": MAX_STEPS},
        "radio": {"reflections": REFLECTIONS[b.kind], "seed": radio_seed},
    }


def _num(x: float) -> str:
    if x == FREQUENCY_HZ:
        return "2.4e9"  # YAML 1.2 float (sar_common.yaml12)
    v = round(float(x), 4)
    return str(int(v)) if v == int(v) and abs(v) < 1e6 else repr(v)


def _flow(value: Any) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return _num(value)
    return str(value)


def mission_yaml(data: dict[str, Any], header: list[str]) -> str:
    """The mission as YAML text: one section per block, one wall or opening per line."""
    lines = [f"# {h}" if h else "#" for h in header]
    lines.append(f"name: {data['name']}")
    victims = "victims" if "victims" in data else "victim"
    for section in ("floorplan", victims, "uav", "grid", "search", "radio"):
        body = data[section]
        if section in ("grid", "search", "radio"):
            lines.append(f"{section}: {_flow(body)}")
            continue
        if section == "victims":
            lines.append("victims:")
            lines.extend(f"  - {_flow(item)}" for item in body)
            continue
        lines.append(f"{section}:")
        for key, value in body.items():
            if key in ("walls", "openings"):
                lines.append(f"  {key}:" + ("" if value else " []"))
                lines.extend(f"    - {_flow(item)}" for item in value)
            else:
                lines.append(f"  {key}: {_flow(value)}")
    return "\n".join(lines) + "\n"
