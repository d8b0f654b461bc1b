"""What a policy file says about how and for what it was trained (`meta`, docs/DESIGN.md section 8).

`PolicyMeta` is the JSON in the file, validated on reading; `PolicyExpectation` is what a caller
flies, so that a policy trained for another mission, grid or encoder is refused with every
difference named.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from companion.policy.errors import PolicyError
from companion.policy.grid import GridMeta
from sar_common.actions import ACTION_DXDY, ACTION_NAMES, HEADINGS_DEG

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "PolicyExpectation", "PolicyMeta"]

FORMAT_NAME = "uav-rf-sar/q-policy"
FORMAT_VERSION = 1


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
