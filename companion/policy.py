"""Q-policies on disk (`q.npz`, DESIGN section 8) and the pure decision step.

A policy file is a NumPy archive with exactly two members:

- `q`: float32 `[n_states, 8]`, the Q-table (action order N, NE, E, SE, S, SW, W, NW);
- `meta`: a 0-d unicode array holding one JSON object: format name and version, state encoder,
  grid (origin, spacing, shape, take-off point), action table (names, headings, grid steps),
  mission name, sha256 and a short summary, receiver antenna, frequency, found threshold,
  algorithm and hyper-parameters, episodes, seed, training wall time.

This module must not import `rf_world`: the flight code (`companion fly`) loads policies on a
real vehicle and gets everything it needs (grid, action table, encoder) from the meta. Loading
validates everything and raises `PolicyError` naming the file and what is wrong; a caller that
knows which mission it flies passes a `PolicyExpectation` and a policy trained for another
mission, grid or encoder is refused with a message listing every difference.

Decisions are pure: `Policy.act(state)` is the greedy action (ties go to the lowest action
index, so a decision is reproducible), and `Policy.decide(observation)` encodes the observation
with the policy's state encoder first. Encoders are pluggable (`register_encoder`): `cell`, the
paper's one-state-per-grid-cell, maps a position to its cell; encoders that need no map position
can be registered later without changing the file format.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ACTION_DXDY",
    "ACTION_NAMES",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "HEADINGS_DEG",
    "CellEncoder",
    "GridMeta",
    "Observation",
    "Policy",
    "PolicyError",
    "PolicyExpectation",
    "PolicyMeta",
    "StateEncoder",
    "encoder_names",
    "load_policy",
    "make_encoder",
    "register_encoder",
    "save_policy",
]

FORMAT_NAME = "uav-rf-sar/q-policy"
FORMAT_VERSION = 1

# The action table of DESIGN section 2, duplicated here on purpose (no rf_world import); a test
# checks it equals rf_world.grid.ACTIONS.
ACTION_NAMES: tuple[str, ...] = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
HEADINGS_DEG: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
ACTION_DXDY: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1))
N_ACTIONS = len(ACTION_NAMES)


class PolicyError(Exception):
    """A policy file is missing, damaged, foreign, or was trained for something else.

    `source` is the file (or `<policy>`), `problem` the headline, `differences` one line per
    mismatch when a policy is refused for another mission, grid or encoder.
    """

    def __init__(self, source: str, problem: str, differences: Iterable[str] = ()) -> None:
        self.source = source
        self.problem = problem
        self.differences = tuple(differences)
        text = f"{source}: {problem}"
        if self.differences:
            text += "".join(f"\n  - {d}" for d in self.differences)
        super().__init__(text)


# --------------------------------------------------------------------------------------------
# Grid and observations


@dataclass(frozen=True)
class GridMeta:
    """The search grid as the policy knows it (plan frame, metres).

    Cell (iy, ix) has its centre at (origin_x + ix*spacing_m, origin_y + iy*spacing_m); its
    state is iy*nx + ix. The MAVLink local NED origin is the take-off point (takeoff_x,
    takeoff_y): north = y - takeoff_y, east = x - takeoff_x.
    """

    origin_x: float
    origin_y: float
    spacing_m: float
    nx: int
    ny: int
    takeoff_x: float
    takeoff_y: float

    @property
    def n_states(self) -> int:
        return self.nx * self.ny

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    def state(self, iy: int, ix: int) -> int:
        return iy * self.nx + ix

    def cell(self, state: int) -> tuple[int, int]:
        """(iy, ix) of a state."""
        iy, ix = divmod(int(state), self.nx)
        return iy, ix

    def cell_of_plan(self, x: float, y: float) -> tuple[int, int]:
        """(iy, ix) of the cell whose centre is nearest to plan point (x, y), clipped."""
        ix = min(max(round((x - self.origin_x) / self.spacing_m), 0), self.nx - 1)
        iy = min(max(round((y - self.origin_y) / self.spacing_m), 0), self.ny - 1)
        return int(iy), int(ix)

    def plan_of_ned(self, north_m: float, east_m: float) -> tuple[float, float]:
        return (self.takeoff_x + east_m, self.takeoff_y + north_m)

    def ned_of_plan(self, x: float, y: float) -> tuple[float, float]:
        """(north_m, east_m) of a plan point."""
        return (y - self.takeoff_y, x - self.takeoff_x)

    def center_plan(self, state: int) -> tuple[float, float]:
        iy, ix = self.cell(state)
        return (self.origin_x + ix * self.spacing_m, self.origin_y + iy * self.spacing_m)

    def center_ned(self, state: int) -> tuple[float, float]:
        """(north_m, east_m) of a state's cell centre."""
        return self.ned_of_plan(*self.center_plan(state))

    def neighbour(self, state: int, action: int) -> int | None:
        """The state one step along `action`, or None off the grid (walls are not known here)."""
        iy, ix = self.cell(state)
        dx, dy = ACTION_DXDY[action]
        ty, tx = iy + dy, ix + dx
        if 0 <= ty < self.ny and 0 <= tx < self.nx:
            return self.state(ty, tx)
        return None

    def target_ned(self, state: int, action: int) -> tuple[float, float]:
        """(north_m, east_m) setpoint of one step along `action` from `state`'s cell centre."""
        north, east = self.center_ned(state)
        dx, dy = ACTION_DXDY[action]
        return (north + dy * self.spacing_m, east + dx * self.spacing_m)

    def to_meta(self) -> dict[str, Any]:
        return {"origin_x": self.origin_x, "origin_y": self.origin_y,
                "spacing_m": self.spacing_m, "nx": self.nx, "ny": self.ny,
                "shape": [self.ny, self.nx],
                "takeoff_x": self.takeoff_x, "takeoff_y": self.takeoff_y}

    @classmethod
    def from_meta(cls, data: Mapping[str, Any], source: str = "<policy>") -> GridMeta:
        def num(key: str) -> float:
            value = data.get(key)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value):
                raise PolicyError(source, f"meta.grid.{key}: expected a finite number, "
                                          f"got {value!r}")
            return float(value)

        def count(key: str) -> int:
            value = data.get(key)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise PolicyError(source, f"meta.grid.{key}: expected a positive integer, "
                                          f"got {value!r}")
            return value

        grid = cls(origin_x=num("origin_x"), origin_y=num("origin_y"),
                   spacing_m=num("spacing_m"), nx=count("nx"), ny=count("ny"),
                   takeoff_x=num("takeoff_x"), takeoff_y=num("takeoff_y"))
        if grid.spacing_m <= 0:
            raise PolicyError(source, f"meta.grid.spacing_m: must be > 0, got {grid.spacing_m}")
        return grid

    def differences(self, other: GridMeta) -> list[str]:
        """Human-readable differences, `self` being the policy's grid and `other` the expected."""
        out = []
        for key in ("origin_x", "origin_y", "spacing_m", "nx", "ny", "takeoff_x", "takeoff_y"):
            a, b = getattr(self, key), getattr(other, key)
            if not math.isclose(a, b, rel_tol=0.0, abs_tol=1e-9):
                out.append(f"grid.{key}: policy has {a:g}, expected {b:g}")
        return out


@dataclass(frozen=True)
class Observation:
    """What the companion knows at a decision: position in MAVLink local NED and the radio.

    `north_m`/`east_m` are relative to the take-off point; `rss_dbm` and `heading_deg` (degrees
    clockwise from north) are the last receiver reading, unused by the `cell` encoder.
    """

    north_m: float
    east_m: float
    rss_dbm: float | None = None
    heading_deg: float | None = None


# --------------------------------------------------------------------------------------------
# State encoders


class StateEncoder(Protocol):
    """Maps an observation to a state index in [0, n_states)."""

    @property
    def name(self) -> str: ...

    @property
    def n_states(self) -> int: ...

    def encode(self, obs: Observation) -> int: ...


@dataclass(frozen=True)
class CellEncoder:
    """The paper's state: one state per grid cell (its "unique RSS label" amounts to this)."""

    grid: GridMeta
    name: str = "cell"

    @property
    def n_states(self) -> int:
        return self.grid.n_states

    def encode(self, obs: Observation) -> int:
        return self.encode_plan(*self.grid.plan_of_ned(obs.north_m, obs.east_m))

    def encode_plan(self, x: float, y: float) -> int:
        """State of a plan-frame point (metres)."""
        return self.grid.state(*self.grid.cell_of_plan(x, y))


EncoderFactory = Callable[["PolicyMeta"], StateEncoder]
_ENCODERS: dict[str, EncoderFactory] = {"cell": lambda meta: CellEncoder(meta.grid)}


def register_encoder(name: str, factory: EncoderFactory) -> None:
    """Make a state encoder available by name (for policies whose meta names it)."""
    if not name or name in _ENCODERS:
        raise ValueError(f"encoder name {name!r} is empty or already registered")
    _ENCODERS[name] = factory


def encoder_names() -> tuple[str, ...]:
    return tuple(sorted(_ENCODERS))


def make_encoder(meta: PolicyMeta) -> StateEncoder:
    try:
        factory = _ENCODERS[meta.encoder]
    except KeyError:
        raise PolicyError("<policy>", f"unknown state encoder {meta.encoder!r} "
                                      f"(known: {', '.join(encoder_names())})") from None
    return factory(meta)


# --------------------------------------------------------------------------------------------
# Meta


@dataclass(frozen=True)
class PolicyMeta:
    """Everything a policy file says about how and for what it was trained.

    `mission_summary` holds a few world facts (victim position, frequency, antennas, start) so
    that a refusal can say what differs, not only that the hashes differ. `hyper` holds the
    training hyper-parameters (alpha, gamma, epsilon schedule, reward options) as plain JSON.
    """

    encoder: str
    grid: GridMeta
    mission_name: str
    mission_sha256: str
    antenna: str
    frequency_hz: float
    threshold_dbm: float
    algorithm: str
    episodes: int
    seed: int
    hyper: Mapping[str, Any] = field(default_factory=dict)
    mission_summary: Mapping[str, Any] = field(default_factory=dict)
    train_wall_s: float = 0.0
    extra: Mapping[str, Any] = field(default_factory=dict)
    format_version: int = FORMAT_VERSION

    def to_json(self) -> str:
        data = {
            "format": FORMAT_NAME,
            "format_version": self.format_version,
            "encoder": self.encoder,
            "grid": self.grid.to_meta(),
            "actions": {"names": list(ACTION_NAMES), "headings_deg": list(HEADINGS_DEG),
                        "dxdy": [list(d) for d in ACTION_DXDY]},
            "mission": {"name": self.mission_name, "sha256": self.mission_sha256,
                        "summary": dict(self.mission_summary)},
            "antenna": self.antenna,
            "frequency_hz": self.frequency_hz,
            "threshold_dbm": self.threshold_dbm,
            "algorithm": self.algorithm,
            "hyper": dict(self.hyper),
            "episodes": self.episodes,
            "seed": self.seed,
            "train_wall_s": self.train_wall_s,
            "extra": dict(self.extra),
        }
        return json.dumps(data, sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str, source: str = "<policy>") -> PolicyMeta:
        try:
            data = json.loads(text)
        except ValueError as exc:
            raise PolicyError(source, f"meta is not valid JSON: {exc}") from exc
        if not isinstance(data, dict):
            raise PolicyError(source, "meta: expected a JSON object")
        if data.get("format") != FORMAT_NAME:
            raise PolicyError(source, f"meta.format: not a Q-policy of this project "
                                      f"(expected {FORMAT_NAME!r}, got {data.get('format')!r})")
        version = data.get("format_version")
        if version != FORMAT_VERSION:
            raise PolicyError(source, f"meta.format_version: this code reads version "
                                      f"{FORMAT_VERSION}, the file has {version!r}")

        def get(key: str, kind: type | tuple[type, ...], where: Mapping[str, Any] = data,
                prefix: str = "meta") -> Any:
            value = where.get(key)
            if isinstance(value, bool) and kind is not bool:
                value = None
            if not isinstance(value, kind):
                raise PolicyError(source, f"{prefix}.{key}: missing or of the wrong type "
                                          f"(got {value!r})")
            return value

        actions = get("actions", dict)
        names = tuple(actions.get("names") or ())
        headings = tuple(float(h) for h in actions.get("headings_deg") or ())
        dxdy = tuple(tuple(d) for d in actions.get("dxdy") or ())
        if names != ACTION_NAMES or headings != HEADINGS_DEG or dxdy != ACTION_DXDY:
            raise PolicyError(source, "meta.actions: the action table differs from this code's "
                                      f"(N, NE, ..., NW as {ACTION_DXDY}); got names {names}, "
                                      f"headings {headings}, steps {dxdy}")
        mission = get("mission", dict)
        grid = GridMeta.from_meta(get("grid", dict), source)
        return cls(
            encoder=get("encoder", str),
            grid=grid,
            mission_name=get("name", str, mission, "meta.mission"),
            mission_sha256=get("sha256", str, mission, "meta.mission"),
            mission_summary=mission.get("summary") or {},
            antenna=get("antenna", str),
            frequency_hz=float(get("frequency_hz", (int, float))),
            threshold_dbm=float(get("threshold_dbm", (int, float))),
            algorithm=get("algorithm", str),
            hyper=get("hyper", dict),
            episodes=get("episodes", int),
            seed=get("seed", int),
            train_wall_s=float(get("train_wall_s", (int, float))),
            extra=data.get("extra") or {},
            format_version=version,
        )


@dataclass(frozen=True)
class PolicyExpectation:
    """What the caller flies: a policy must have been trained for exactly this.

    Fields left None are not checked. Build it from the mission on the simulation side
    (`companion.evaluation` does); the flight side may know only the grid.
    """

    mission_name: str | None = None
    mission_sha256: str | None = None
    mission_summary: Mapping[str, Any] | None = None
    grid: GridMeta | None = None
    encoder: str | None = None

    def differences(self, meta: PolicyMeta) -> list[str]:
        out: list[str] = []
        if self.mission_name is not None and meta.mission_name != self.mission_name:
            out.append(f"mission name: policy trained for {meta.mission_name!r}, "
                       f"this mission is {self.mission_name!r}")
        if self.mission_sha256 is not None and meta.mission_sha256 != self.mission_sha256:
            out.append(f"mission sha256: policy {meta.mission_sha256[:12]}..., "
                       f"this mission {self.mission_sha256[:12]}...")
            for key, want in (self.mission_summary or {}).items():
                have = meta.mission_summary.get(key)
                if have != want:
                    out.append(f"mission {key}: policy has {have!r}, this mission {want!r}")
        if self.encoder is not None and meta.encoder != self.encoder:
            out.append(f"encoder: policy uses {meta.encoder!r}, expected {self.encoder!r}")
        if self.grid is not None:
            out.extend(meta.grid.differences(self.grid))
        return out


# --------------------------------------------------------------------------------------------
# The policy


@dataclass(frozen=True, eq=False)
class Policy:
    """A Q-table with its meta; `act` is the pure greedy decision step."""

    q: NDArray[np.float32]
    meta: PolicyMeta

    def __post_init__(self) -> None:
        _check_table(self.q, self.meta, "<policy>")

    @cached_property
    def encoder(self) -> StateEncoder:
        return make_encoder(self.meta)

    @property
    def grid(self) -> GridMeta:
        return self.meta.grid

    def act(self, state: int, exclude: Iterable[int] = ()) -> int:
        """Greedy action at `state`; ties go to the lowest index.

        `exclude` lists actions known not to work here (e.g. a move the autopilot just refused
        at a wall): they are skipped, so a drone that bumps a wall does not ask for it again.
        Raises `PolicyError` for a state outside the table or when every action is excluded.
        """
        if not 0 <= state < self.q.shape[0]:
            raise PolicyError("<policy>", f"state {state} outside the table "
                                          f"(0..{self.q.shape[0] - 1})")
        row = self.q[state].astype(np.float64)
        for a in exclude:
            row[int(a)] = -np.inf
        if not np.isfinite(row).any():
            raise PolicyError("<policy>", f"every action is excluded at state {state}")
        return int(np.argmax(row))

    def decide(self, obs: Observation, exclude: Iterable[int] = ()) -> int:
        """Encode the observation, then `act`."""
        return self.act(self.encoder.encode(obs), exclude)

    def greedy_actions(self) -> NDArray[np.int64]:
        """[n_states] greedy action of every state (same tie rule as `act`)."""
        return np.argmax(self.q, axis=1).astype(np.int64)

    def check(self, expect: PolicyExpectation, source: str = "<policy>") -> None:
        """Refuse (`PolicyError`) a policy trained for another mission, grid or encoder."""
        diffs = expect.differences(self.meta)
        if diffs:
            raise PolicyError(source, "policy was trained for something else", diffs)


def _check_table(q: Any, meta: PolicyMeta, source: str) -> None:
    if not isinstance(q, np.ndarray) or q.dtype != np.float32 or q.ndim != 2:
        raise PolicyError(source, f"q: expected a float32 [n_states, {N_ACTIONS}] array, got "
                                  f"{getattr(q, 'dtype', type(q).__name__)} "
                                  f"{getattr(q, 'shape', '')}")
    want = (meta.grid.n_states, N_ACTIONS)
    if q.shape != want:
        raise PolicyError(source, f"q: shape {q.shape} does not match the grid "
                                  f"({meta.grid.ny} x {meta.grid.nx} cells, {N_ACTIONS} actions)")
    if not np.isfinite(q).all():
        raise PolicyError(source, "q: holds NaN or infinite values")


def save_policy(path: str | Path, policy: Policy) -> Path:
    """Write `policy` to `path` (a .npz), atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, q=np.ascontiguousarray(policy.q, dtype=np.float32),
                            meta=np.array(policy.meta.to_json()))
    os.replace(tmp, path)
    return path


def load_policy(path: str | Path, expect: PolicyExpectation | None = None) -> Policy:
    """Read and validate a policy file; with `expect`, refuse one trained for something else."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise PolicyError(source, "no such policy file")
    if not zipfile.is_zipfile(path):
        raise PolicyError(source, "not a .npz archive (damaged, or not a policy file)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            members = set(npz.files)
            if members != {"q", "meta"}:
                raise PolicyError(source, f"not a Q-policy archive: members {sorted(members)}, "
                                          "expected ['meta', 'q']")
            q = npz["q"]
            meta_arr = npz["meta"]
    except PolicyError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise PolicyError(source, f"not a readable .npz archive ({exc})") from exc
    if meta_arr.shape != () or meta_arr.dtype.kind != "U":
        raise PolicyError(source, "meta: expected a JSON string")
    meta = PolicyMeta.from_json(str(meta_arr), source)
    if meta.encoder not in _ENCODERS:
        raise PolicyError(source, f"meta.encoder: unknown state encoder {meta.encoder!r} "
                                  f"(known: {', '.join(encoder_names())})")
    _check_table(q, meta, source)
    policy = Policy(q=q, meta=meta)
    if expect is not None:
        policy.check(expect, source)
    return policy
