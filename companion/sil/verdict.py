"""A SIL flight for several phones judged on the truth, declaration by declaration (issue 18).

Each `victim_found` of the flight (`declarations` in its summary) names a phone (`tx_id`) and
where the drone was. A victim is `found` when its first declaration is within
`search.found_radius_m` (horizontal) of its true position, `false` when that declaration is
farther, `missed` when none names it. Every declaration farther than the radius from the
victim it names, or naming an id the truth does not have, is a false find of that id. The
search succeeds only when every victim was found and no declaration was false.

A receiver without ids (one phone, today's payload) declares with `tx_id` None: that is the
mission's one victim.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["PhonesVerdict", "VictimVerdict", "judge_phones"]


@dataclass(frozen=True)
class VictimVerdict:
    """One victim of the truth: found, false (declared elsewhere) or missed (plan metres)."""

    tx_id: str
    victim_xy: tuple[float, float]
    outcome: str
    declared_xy: tuple[float, float] | None = None
    distance_m: float | None = None
    steps: int | None = None

    def json(self) -> dict[str, Any]:
        return {"tx_id": self.tx_id, "victim_xy": list(self.victim_xy), "outcome": self.outcome,
                "declared_xy": None if self.declared_xy is None else list(self.declared_xy),
                "distance_m": None if self.distance_m is None else round(self.distance_m, 3),
                "steps": self.steps}


@dataclass(frozen=True)
class PhonesVerdict:
    """Every victim's verdict and the false finds per id (ids the truth lacks included)."""

    victims: tuple[VictimVerdict, ...]
    false_finds: dict[str, int] = field(default_factory=dict)

    @property
    def found_all(self) -> bool:
        return all(v.outcome == "found" for v in self.victims)

    @property
    def success(self) -> bool:
        """Every victim found and no declaration false (the exit status 0 of a search)."""
        return self.found_all and not self.false_finds

    def figures(self) -> dict[str, Any]:
        """The summary keys of docs/DESIGN.md section 11, for this one search."""
        n = len(self.victims)
        return {"found_all_rate": 1.0 if self.found_all else 0.0,
                "victim_success_rate": sum(v.outcome == "found" for v in self.victims) / n,
                "false_find_rate": sum(v.outcome == "false" for v in self.victims) / n,
                "false_finds": dict(self.false_finds),
                "false_declarations": sum(self.false_finds.values())}


def judge_phones(declarations: Sequence[dict[str, Any]],
                 victims: Sequence[tuple[str, tuple[float, float]]], radius_m: float, *,
                 unnamed: bool) -> PhonesVerdict:
    """`declarations`: the flight's (`tx_id`, `position` [x, y], `steps`); `victims`: the
    truth's (id, (x, y)); `unnamed`: the truth is one phone served without an id."""
    truth = dict(victims)
    first: dict[str, tuple[tuple[float, float], float, int | None]] = {}
    false: Counter[str] = Counter()
    for d in declarations:
        tx_id = d.get("tx_id")
        if tx_id is None and unnamed:
            tx_id = victims[0][0]
        pos = d.get("position")
        if not isinstance(tx_id, str) or not (isinstance(pos, list) and len(pos) == 2):
            false[str(tx_id)] += 1
            continue
        xy = (float(pos[0]), float(pos[1]))
        where = truth.get(tx_id)
        if where is None:
            false[tx_id] += 1  # an id the truth does not have
            continue
        gap = math.dist(xy, where)
        if gap > radius_m:
            false[tx_id] += 1
        steps = d.get("steps")
        first.setdefault(tx_id, (xy, gap, steps if isinstance(steps, int) else None))
    out = []
    for tx_id, xy in victims:
        if tx_id not in first:
            out.append(VictimVerdict(tx_id, xy, "missed"))
            continue
        declared, gap, steps = first[tx_id]
        out.append(VictimVerdict(tx_id, xy, "found" if gap <= radius_m else "false", declared,
                                 gap, steps))
    return PhonesVerdict(tuple(out), dict(false))
