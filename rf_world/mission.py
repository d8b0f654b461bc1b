"""Mission files (`missions/*.yaml`): parsed at the edge into frozen, validated values.

The field names are the contract of docs/DESIGN.md section 3. Every error names the file, the key
path and the offending value (`MissionError`). Parsing is strict: unknown keys, wrong types and
non-positive sizes are refused; geometric sanity (walls inside the plan, openings on a wall,
victim and start clear of walls) is checked after the schema, with `rf_world.geometry`; the
floor-plan models themselves live in `rf_world.floorplan`, which the geometry is built on.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, ValidationError

from rf_world.errors import MissionError
from rf_world.floorplan import (
    Floorplan,
    FrozenModel,
    NonNegative,
    Opening,
    OuterWalls,
    Point,
    Positive,
    Wall,
)
from rf_world.geometry import FloorPlanGeometry, find_host_wall
from sar_common.yaml12 import Yaml12Loader

__all__ = [
    "Antenna",
    "Epsilon",
    "Floorplan",
    "Grid",
    "Mission",
    "Opening",
    "OuterWalls",
    "Radio",
    "Receiver",
    "Search",
    "Shadowing",
    "Training",
    "Uav",
    "Victim",
    "Wall",
    "load_mission",
    "parse_mission",
]

class Antenna(FrozenModel):
    pattern: Literal["omni", "directional"] = "omni"
    boresight_deg: float | None = None
    gain_dbi: float = 0.0
    beamwidth_deg: Positive = 65.0
    front_to_back_db: Positive = 30.0


class Victim(FrozenModel):
    position: Point | None = None  # the truth for rf-world; absent where the victim is unknown
    height_m: NonNegative = 1.0
    tx_power_dbm: float = 25.0
    frequency_hz: Positive = 2.4e9
    antenna: Antenna = Antenna()


class Receiver(FrozenModel):
    antenna: Antenna = Antenna(pattern="directional")
    sensitivity_dbm: float = -95.0  # below it: no signal (docs/DESIGN.md section 4.6)


class Uav(FrozenModel):
    start: Point
    altitude_m: Positive = 1.5
    speed_mps: Positive = 1.0
    radius_m: Positive = 0.3
    receiver: Receiver = Receiver()


class Grid(FrozenModel):
    spacing_m: Positive = 1.0


class Search(FrozenModel):
    found_radius_m: Positive = 2.0
    found_threshold_dbm: float | None = None  # overrides the rule (rf_world.radio.threshold)
    found_rule: Literal["ring", "paper"] = "ring"
    max_steps: Annotated[int, Field(gt=0)] = 500
    samples_per_step: Annotated[int, Field(gt=0)] = 1
    on_found: Literal["hover", "land", "rtl"] = "land"
    eval_starts: tuple[Point, ...] = ()


class Shadowing(FrozenModel):
    sigma_db: NonNegative = 0.0
    corr_m: Positive = 6.0


class Radio(FrozenModel):
    reflections: Annotated[int, Field(ge=0, le=6)] = 2  # image-method order (walls, floor, ceiling)
    shadowing: Shadowing = Shadowing()
    fading: Literal["none", "rician", "rayleigh"] = "none"
    rician_k_db: float = 6.0
    noise_db: NonNegative = 0.0
    combine: Literal["incoherent", "coherent"] = "incoherent"
    seed: int = 0


class Epsilon(FrozenModel):
    start: Annotated[float, Field(ge=0, le=1)] = 1.0
    end: Annotated[float, Field(ge=0, le=1)] = 0.05
    decay_episodes: Annotated[int, Field(ge=0)] = 20000


class Training(FrozenModel):
    episodes: Annotated[int, Field(gt=0)] = 30000
    starts: Literal["mission", "random"] = "mission"
    alpha: Annotated[float, Field(gt=0, le=1)] = 0.1
    gamma: Annotated[float, Field(ge=0, le=1)] = 0.95
    epsilon: Epsilon = Epsilon()
    seed: int = 0
    algorithm: Literal["paper", "default"] = "default"  # companion.training.config.ALGORITHMS
    encoder: str = "cell"


class Mission(FrozenModel):
    """One search: building, victim, drone, grid, radio model and training settings."""

    name: Annotated[str, Field(min_length=1)]
    floorplan: Floorplan
    victim: Victim
    uav: Uav
    grid: Grid = Grid()
    search: Search = Search()
    radio: Radio = Radio()
    training: Training = Training()

    def canonical_json(self) -> str:
        """The parsed form as canonical JSON (defaults filled in): what the hash covers."""
        return json.dumps(self.model_dump(mode="json", by_alias=True), sort_keys=True,
                          separators=(",", ":"))

    @property
    def sha256(self) -> str:
        """sha256 of the parsed form: the same mission written differently hashes the same."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    def victim_xy(self) -> tuple[float, float]:
        """The victim's plan position (m); `MissionError` when the mission gives none."""
        p = self.victim.position
        if p is None:
            raise MissionError(self.name, "victim.position", None,
                               "the mission has no victim.position; give one, "
                               "or pass --victim X,Y")
        return (float(p[0]), float(p[1]))

    def with_victim(self, xy: tuple[float, float] | Point) -> Mission:
        """A copy with the victim at `xy`, validated like the file (inside, not in a wall)."""
        return self.with_changes(victim={"position": (float(xy[0]), float(xy[1]))})

    def with_changes(self, **sections: Any) -> Mission:
        """A copy with whole sections or nested fields replaced, re-validated.

        `mission.with_changes(victim={"frequency_hz": 5e9})` merges into the section.
        """
        data = self.model_dump(mode="python", by_alias=True)
        for key, value in sections.items():
            if isinstance(value, dict) and isinstance(data.get(key), dict):
                data[key] = _deep_merge(data[key], value)
            else:
                data[key] = value
        return parse_mission(_tuplify(data), source=f"<{self.name} with changes>")


def _deep_merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _tuplify(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _tuplify(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return tuple(_tuplify(v) for v in value)
    return value


class _Loader(Yaml12Loader):
    """The shared YAML 1.2 float rule (`2.4e9` is a number), and sequences as tuples."""


_Loader.add_constructor(
    "tag:yaml.org,2002:seq",
    lambda loader, node: tuple(loader.construct_sequence(node, deep=True)),  # type: ignore[arg-type]
)


def _format_loc(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in {"tuple[float, float]", "function-after"} or "[" in str(part):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "<top>"


def parse_mission(data: Any, *, source: str = "<mission>") -> Mission:
    """Validate a decoded mapping into a `Mission`; raise `MissionError` naming the key path."""
    if not isinstance(data, dict):
        raise MissionError(source, "<top>", data, "expected a mapping of mission sections")
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = _format_loc(tuple(err["loc"]))
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        raise MissionError(source, loc, err.get("input"), msg) from exc
    _check_geometry(mission, source)
    return mission


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission YAML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionError(str(path), "<file>", None, f"cannot read: {exc.strerror}") from exc
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise MissionError(str(path), "<yaml>", None, f"not valid YAML: {exc}") from exc
    return parse_mission(data, source=str(path))


def _check_geometry(m: Mission, source: str) -> None:
    """Sanity of the plan beyond types: everything inside, openings on walls, points clear."""
    w, h = m.floorplan.size_m

    def inside(p: Point) -> bool:
        return 0.0 <= p[0] <= w and 0.0 <= p[1] <= h and all(map(math.isfinite, p))

    for i, wall in enumerate(m.floorplan.walls):
        for key, p in (("from", wall.start), ("to", wall.end)):
            if not inside(p):
                raise MissionError(source, f"floorplan.walls[{i}].{key}", list(p),
                                   f"outside the plan (0..{w:g}, 0..{h:g})")
        if math.dist(wall.start, wall.end) <= 0:
            raise MissionError(source, f"floorplan.walls[{i}]", list(wall.start),
                               "wall has zero length")
    for i, op in enumerate(m.floorplan.openings):
        if find_host_wall(m.floorplan, op) is None:
            raise MissionError(source, f"floorplan.openings[{i}].center", list(op.center),
                               "not on any wall (an opening must lie on the wall it cuts)")
    geo = FloorPlanGeometry(m.floorplan)
    checks = [("uav.start", m.uav.start, m.uav.radius_m)]
    if m.victim.position is not None:
        checks.insert(0, ("victim.position", m.victim.position, 0.0))
    for key, p, clearance in checks:
        if not inside(p):
            raise MissionError(source, key, list(p), f"outside the plan (0..{w:g}, 0..{h:g})")
        if geo.clearance(p) <= clearance:
            raise MissionError(source, key, list(p),
                               f"inside a wall or closer than {clearance:g} m to one")
    for i, p in enumerate(m.search.eval_starts):
        if not inside(p) or geo.clearance(p) <= m.uav.radius_m:
            raise MissionError(source, f"search.eval_starts[{i}]", list(p),
                               "outside the plan or inside a wall")
    ceiling = m.floorplan.wall_height_m
    for key, z in (("victim.height_m", m.victim.height_m), ("uav.altitude_m", m.uav.altitude_m)):
        if z >= ceiling:
            raise MissionError(source, key, z, f"must be below the ceiling ({ceiling:g} m)")
