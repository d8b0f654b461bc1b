"""Mission files (`missions/*.yaml`): parsed at the edge into frozen, validated values.

The field names are the contract of docs/DESIGN.md section 3. Every error names the file, the key
path and the offending value (`MissionError`). Parsing is strict: unknown keys, wrong types and
non-positive sizes are refused; geometric sanity (walls inside the plan, openings on a wall,
victims and start clear of walls) is checked after the schema, with `rf_world.geometry`; the
floor-plan models themselves live in `rf_world.floorplan`, which the geometry is built on.

Victims: `victim:` (one) or `victims:` (a list, each with an `id`; issue 18). Both parse into
`Mission.victims`; `Mission.victim` is the first. A mission written the one-victim way without
an `id` keeps today's canonical form, so its `sha256` (what map and policy caches are keyed
by) is today's.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, SerializerFunctionWrapHandler, ValidationError, model_serializer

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
    "Traffic",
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


# A phone's id: a MAC address (aa:bb:cc:dd:ee:ff), `phone-1`, ...; no spaces, no `@` (the
# `--victim ID@X,Y` separator), so that it fits flags, Zenoh payloads and file names.
VictimId = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._:-]+$")]


class Traffic(FrozenModel):
    """What a phone transmits: frames at random times (`rf_world.frames`), on its carrier.

    Defaults: an idle phone's Wi-Fi probe requests heard on one 2.4 GHz channel. A probe request
    is sent at the 1 Mb/s DSSS basic rate: 192 us of long PLCP preamble and header (IEEE
    802.11-2020, clause 16) plus about 140 bytes of frame (SSID, rates, HT/VHT capability
    elements) at 8 us a byte, about 1.3 ms on air. Scanning phones send probe requests in bursts
    of one or two per channel per scan, a scan every few seconds (screen on, no network) to
    minutes (screen off) (Hu et al., "Is There WiFi Yet?", arXiv:1502.01222, 2015; Freudiger,
    "How talkative is your mobile device?", ACM WiSec 2015). 2 frames/s is the active end: a
    phone that has lost its network and keeps looking for one. Set it per phone. It matters
    where victims have ids (heard as frames); one victim without an id is read every pose.
    """

    frames_per_s: Positive = 2.0   # mean frames per second on the receiver's channel
    airtime_s: Positive = 1.3e-3   # time on air of one frame (s)


DEFAULT_TRAFFIC = Traffic()


class Victim(FrozenModel):
    """One phone: where it is (the truth, absent where unknown), its radio, its traffic."""

    id: VictimId | None = None  # required in `victims:` entries (default phone-<n>)
    position: Point | None = None  # the truth for rf-world; absent where the victim is unknown
    height_m: NonNegative = 1.0
    tx_power_dbm: float = 25.0
    frequency_hz: Positive = 2.4e9  # its channel: phones on the same carrier interfere
    antenna: Antenna = Antenna()
    traffic: Traffic | None = None  # None: `DEFAULT_TRAFFIC`

    @property
    def frames(self) -> Traffic:
        """The traffic of this phone, the default idle phone's when the file gives none."""
        return self.traffic if self.traffic is not None else DEFAULT_TRAFFIC

    @model_serializer(mode="wrap")
    def _without_absent(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # `id` and `traffic` are new (issue 18): left out when absent, so that the canonical
        # form, and the hash, of every mission written before them stays what it was.
        out: dict[str, Any] = handler(self)
        for key in ("id", "traffic"):
            if out.get(key) is None:
                out.pop(key, None)
        return out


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
    """One search: building, victims, drone, grid, radio model and training settings.

    Build it with `parse_mission` or `load_mission` (they accept `victim:` or `victims:`).
    """

    name: Annotated[str, Field(min_length=1)]
    floorplan: Floorplan
    victims: Annotated[tuple[Victim, ...], Field(min_length=1)]
    uav: Uav
    grid: Grid = Grid()
    search: Search = Search()
    radio: Radio = Radio()
    training: Training = Training()

    @property
    def victim(self) -> Victim:
        """The first victim (the only one of a one-victim mission)."""
        return self.victims[0]

    @property
    def one_victim_form(self) -> bool:
        """Written as today's `victim:`: one victim without an id (no per-id readings)."""
        return len(self.victims) == 1 and self.victims[0].id is None

    def victim_ids(self) -> tuple[str, ...]:
        """The victims' ids, in order (`phone-1` for an unnamed one-victim mission)."""
        return tuple(v.id or f"phone-{i + 1}" for i, v in enumerate(self.victims))

    @model_serializer(mode="wrap")
    def _file_form(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # The form a file would take: `victim:` for one unnamed victim (today's canonical form
        # and hash), else `victims:` with each entry's traffic filled in.
        out: dict[str, Any] = {}
        for key, value in handler(self).items():
            if key != "victims":
                out[key] = value
            elif self.one_victim_form:
                out["victim"] = value[0]
            else:
                out["victims"] = [{**v, "traffic": v.get("traffic") or
                                   DEFAULT_TRAFFIC.model_dump()} for v in value]
        return out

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
        """A copy with the (first) victim at `xy`, validated like the file (inside, not in a
        wall)."""
        return self.with_changes(victim={"position": (float(xy[0]), float(xy[1]))})

    def single_victim(self, index: int) -> Mission:
        """The mission with victim `index` as its only one, in the one-victim form (no id, no
        traffic: what propagation depends on), so its maps and caches are today's."""
        v = self.victims[index].model_dump(mode="python")
        v.pop("id", None)
        v.pop("traffic", None)
        data = self.model_dump(mode="python", by_alias=True)
        data.pop("victims", None)
        data["victim"] = v
        return parse_mission(_tuplify(data), source=f"<{self.name} victim {index}>")

    def with_changes(self, **sections: Any) -> Mission:
        """A copy with whole sections or nested fields replaced, re-validated.

        `mission.with_changes(victim={"frequency_hz": 5e9})` merges into the section (into the
        first victim of a `victims:` mission); `victims=(...)` replaces the list.
        """
        data = self.model_dump(mode="python", by_alias=True)
        if "victims" in sections:
            data.pop("victim", None)
        if "victim" in sections and "victims" in data:
            first, *rest = data["victims"]
            value = sections["victim"]
            first = _deep_merge(first, value) if isinstance(value, dict) else value
            data["victims"] = [first, *rest]
            sections = {k: v for k, v in sections.items() if k != "victim"}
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


def parse_mission(data: Any, *, source: str = "<mission>",
                  redact_positions: bool = False) -> Mission:
    """Validate a decoded mapping into a `Mission`; raise `MissionError` naming the key path.

    `redact_positions`: drop every victim's `position` unread (what a flight may know).
    """
    if not isinstance(data, dict):
        raise MissionError(source, "<top>", data, "expected a mapping of mission sections")
    data, one = _victims_list(data, source)
    if redact_positions:
        data["victims"] = tuple({k: v for k, v in entry.items() if k != "position"}
                                if isinstance(entry, dict) else entry
                                for entry in data["victims"])
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = _format_loc(tuple(err["loc"]))
        if one and (loc == "victims[0]" or loc.startswith("victims[0].")):
            loc = "victim" + loc[len("victims[0]"):]
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        raise MissionError(source, loc, err.get("input"), msg) from exc
    _check_ids(mission, source)
    _check_geometry(mission, source, one_victim=one)
    return mission


def _victims_list(data: dict[str, Any], source: str) -> tuple[dict[str, Any], bool]:
    """The mapping with `victim:` turned into `victims:` (a list of one), and whether the file
    used the one-victim form. Entries of `victims:` without an id get `phone-<n>`."""
    if "victim" in data and "victims" in data:
        raise MissionError(source, "victims", None,
                           "give victim: (one) or victims: (a list), not both")
    if "victim" in data:
        out = {("victims" if k == "victim" else k): ((v,) if k == "victim" else v)
               for k, v in data.items()}
        return out, True
    if "victims" not in data:
        raise MissionError(source, "victim", None,
                           "Field required (victim: or victims: is required)")
    entries = data["victims"]
    if not isinstance(entries, tuple | list) or not entries:
        raise MissionError(source, "victims", entries,
                           "expected a non-empty list of victims, each {id, position, ...}")
    named = tuple({"id": f"phone-{i + 1}", **e} if isinstance(e, dict) and "id" not in e else e
                  for i, e in enumerate(entries))
    return {**data, "victims": named}, False


def _check_ids(m: Mission, source: str) -> None:
    seen: dict[str, int] = {}
    for i, v in enumerate(m.victims):
        if v.id is None:
            continue
        if v.id in seen:
            raise MissionError(source, f"victims[{i}].id", v.id,
                               f"duplicate id (also victims[{seen[v.id]}].id); ids must be "
                               "unique")
        seen[v.id] = i


def load_mission(path: str | Path, *, redact_positions: bool = False) -> Mission:
    """Read and validate a mission YAML file (`redact_positions`: see `parse_mission`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionError(str(path), "<file>", None, f"cannot read: {exc.strerror}") from exc
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise MissionError(str(path), "<yaml>", None, f"not valid YAML: {exc}") from exc
    return parse_mission(data, source=str(path), redact_positions=redact_positions)


def _check_geometry(m: Mission, source: str, *, one_victim: bool = True) -> None:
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
    def key_of(i: int) -> str:
        return "victim" if one_victim else f"victims[{i}]"

    checks = [(f"{key_of(i)}.position", v.position, 0.0)
              for i, v in enumerate(m.victims) if v.position is not None]
    checks.append(("uav.start", m.uav.start, m.uav.radius_m))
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
    for i, v in enumerate(m.victims):
        if v.frames.airtime_s * v.frames.frames_per_s >= 1.0:
            raise MissionError(source, f"{key_of(i)}.traffic", v.frames.model_dump(),
                               "frames_per_s x airtime_s must be below 1 (a phone cannot be "
                               "on air all the time)")
    ceiling = m.floorplan.wall_height_m
    heights = [(f"{key_of(i)}.height_m", v.height_m) for i, v in enumerate(m.victims)]
    for key, z in (*heights, ("uav.altitude_m", m.uav.altitude_m)):
        if z >= ceiling:
            raise MissionError(source, key, z, f"must be below the ceiling ({ceiling:g} m)")
