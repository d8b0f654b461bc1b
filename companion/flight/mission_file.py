"""The few mission facts the flight needs, read from the mission YAML without `rf_world`.

The companion on a real vehicle knows the building only as far as the mission file says:
take-off point, altitude, grid, search limits and, for the trajectory plot, the walls. The full
schema and its validation live in `rf_world.mission`; here unknown keys are ignored and only the
keys read are checked, each error naming the file, the key and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from companion.policy import GridMeta
from sar_common.yaml12 import load_yaml

__all__ = ["FlightMission", "MissionFileError", "Segment"]


class MissionFileError(ValueError):
    """The mission file is unreadable or a key the flight needs is missing or wrong."""

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: {key}: {problem}")


@dataclass(frozen=True)
class Segment:
    """A wall (or opening) for drawing: plan-frame end points (m), kind and width (m)."""

    x0: float
    y0: float
    x1: float
    y1: float
    kind: Literal["wall", "door", "window"]
    width_m: float = 0.0
    material: str = ""
    """A wall's material (mission file `material`; empty for an opening)."""
    thickness_m: float = 0.0


@dataclass(frozen=True)
class FlightMission:
    """What `companion fly --mission` reads (plan frame metres, as in docs/DESIGN.md section 3)."""

    source: str
    name: str
    size_m: tuple[float, float]
    start: tuple[float, float]
    altitude_m: float
    speed_mps: float
    spacing_m: float
    max_steps: int
    samples_per_step: int
    on_found: Literal["hover", "land", "rtl"]
    walls: tuple[Segment, ...]
    openings: tuple[Segment, ...]
    outer_walls: Segment = Segment(0.0, 0.0, 0.0, 0.0, "wall")
    """The outer walls' material and thickness (its end points are unused)."""
    found_radius_m: float = 2.0
    """`search.found_radius_m`: how far from the victim a find counts (the ground's circle)."""

    @classmethod
    def load(cls, path: str | Path) -> FlightMission:
        source = str(path)
        try:
            data = load_yaml(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            raise MissionFileError(source, "<file>", f"cannot read: {exc.strerror}") from exc
        except yaml.YAMLError as exc:
            raise MissionFileError(source, "<yaml>", f"not valid YAML: {exc}") from exc
        if not isinstance(data, dict):
            raise MissionFileError(source, "<top>", "expected a mapping of mission sections")
        r = _Reader(source, data)
        size = r.pair("floorplan.size_m")
        walls = []
        for i, w in enumerate(r.get("floorplan.walls", [])):
            key = f"floorplan.walls[{i}]"
            a = _Reader(source, w, key).pair("from")
            b = _Reader(source, w, key).pair("to")
            wr = _Reader(source, w, key)
            walls.append(Segment(a[0], a[1], b[0], b[1], "wall",
                                 material=str(wr.get("material", "")),
                                 thickness_m=wr.number("thickness_m", 0.2)))
        openings = []
        for i, o in enumerate(r.get("floorplan.openings", [])):
            orr = _Reader(source, o, f"floorplan.openings[{i}]")
            cx, cy = orr.pair("center")
            kind = orr.get("kind")
            if kind not in ("door", "window"):
                raise MissionFileError(source, f"floorplan.openings[{i}].kind",
                                       f"expected door or window, got {kind!r}")
            openings.append(Segment(cx, cy, cx, cy, kind, orr.number("width_m")))
        on_found = r.get("search.on_found", "land")
        if on_found not in ("hover", "land", "rtl"):
            raise MissionFileError(source, "search.on_found",
                                   f"expected hover, land or rtl, got {on_found!r}")
        return cls(source=source, name=str(r.get("name")), size_m=size,
                   start=r.pair("uav.start"), altitude_m=r.number("uav.altitude_m", 1.5),
                   speed_mps=r.number("uav.speed_mps", 1.0),
                   spacing_m=r.number("grid.spacing_m", 1.0),
                   max_steps=int(r.number("search.max_steps", 500)),
                   samples_per_step=int(r.number("search.samples_per_step", 1)),
                   on_found=on_found, walls=tuple(walls), openings=tuple(openings),
                   outer_walls=Segment(0.0, 0.0, 0.0, 0.0, "wall",
                                       material=str(r.get("floorplan.outer_walls.material", "")),
                                       thickness_m=r.number("floorplan.outer_walls.thickness_m",
                                                            0.3)),
                   found_radius_m=r.number("search.found_radius_m", 2.0))

    def grid(self) -> GridMeta:
        """The search grid: cell centres aligned with the take-off point, inside the plan."""
        return GridMeta.aligned(self.size_m, self.spacing_m, self.start)


class _Reader:
    def __init__(self, source: str, data: Any, prefix: str = "") -> None:
        self.source = source
        self.data = data
        self.prefix = prefix

    def _key(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def get(self, key: str, default: Any = ...) -> Any:
        node = self.data
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                if default is ...:
                    raise MissionFileError(self.source, self._key(key), "missing")
                return default
            node = node[part]
        return node

    def number(self, key: str, default: float | None = None) -> float:
        value = self.get(key, ... if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int | float) or \
                not math.isfinite(value):
            raise MissionFileError(self.source, self._key(key),
                                   f"expected a number, got {value!r}")
        return float(value)

    def pair(self, key: str) -> tuple[float, float]:
        value = self.get(key)
        if not isinstance(value, list | tuple) or len(value) != 2:
            raise MissionFileError(self.source, self._key(key),
                                   f"expected [x, y] in metres, got {value!r}")
        sub = _Reader(self.source, {"a": value[0], "b": value[1]}, self._key(key))
        return (sub.number("a"), sub.number("b"))
