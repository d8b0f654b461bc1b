"""`--victim [ID@]X,Y` (repeatable): the truth a receiver serves, placed into the mission.

Shared by `rf-world serve` and `companion sil`. Errors are `ValueError`s that name the flag.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

from rf_world.errors import MissionError
from rf_world.mission import Mission

__all__ = ["parse_victim_spec", "victim_argv", "with_victim_flag", "with_victim_flags"]

_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)")


def victim_argv(argv: Sequence[str]) -> list[str]:
    """`argv` with `--victim -5,5` written `--victim=-5,5`, so that argparse takes a value
    starting with a minus (and a comma: not a negative number to it) as the flag's value."""
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        a = argv[i]
        if a == "--victim" and i + 1 < len(argv) and (
                _NEGATIVE_VALUE.match(argv[i + 1]) or
                (argv[i + 1].startswith("-") and "@" in argv[i + 1])):
            out.append(f"--victim={argv[i + 1]}")
            next(it, None)
        else:
            out.append(a)
    return out


def parse_victim_spec(spec: str) -> tuple[str | None, tuple[float, float]]:
    """`ID@X,Y` or `X,Y` (plan metres) as (id or None, (x, y)); ValueError naming the flag."""
    vid, at, xy_text = spec.rpartition("@")
    if at and not vid:
        raise ValueError(f"--victim {spec}: empty id before '@' (ID@X,Y or X,Y)")
    parts = xy_text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        xy = (float(parts[0]), float(parts[1]))
    except ValueError:
        raise ValueError(f"--victim: expected X,Y or ID@X,Y in plan metres (e.g. 55,38 or "
                         f"phone-1@55,38), got {spec!r}") from None
    return (vid or None), xy


def with_victim_flag(mission: Mission, victim: str | None) -> Mission:
    """One `--victim` (or none): see `with_victim_flags`."""
    return with_victim_flags(mission, [] if victim is None else [victim])


def with_victim_flags(mission: Mission, victims: Sequence[str] | None) -> Mission:
    """The mission with the truth of the `--victim` flags placed in it, validated like the file
    (inside the plan, not in a wall, ids unique); ValueError naming the flag.

    No flag: the mission's own positions, which every victim must have. One `X,Y` on a
    mission with one unnamed victim: today's one-victim mission, moved. Otherwise the flags
    are the victims, in order: the i-th takes the mission's i-th victim's radio and traffic
    (the first's beyond the mission's list) and the flag's id, else that victim's, else
    `phone-<i>`; mission victims beyond the flags are left out.
    """
    specs = list(victims or [])
    if not specs:
        for i, v in enumerate(mission.victims):
            if v.position is None:
                what = "victim.position" if mission.one_victim_form else \
                    f"a position for victims[{i}] ({mission.victim_ids()[i]})"
                raise ValueError(f"{mission.name}: the mission has no {what}: pass "
                                 "--victim X,Y (plan metres), the truth this receiver serves")
        return mission
    parsed = [parse_victim_spec(s) for s in specs]
    w, h = mission.floorplan.size_m
    for spec, (_vid, xy) in zip(specs, parsed, strict=True):
        if not all(map(math.isfinite, xy)) or not (0 <= xy[0] <= w and 0 <= xy[1] <= h):
            raise ValueError(f"--victim {spec}: outside the plan (0..{w:g}, 0..{h:g})")
    if len(parsed) == 1 and parsed[0][0] is None and mission.one_victim_form:
        return _placed(mission, specs, lambda: mission.with_victim(parsed[0][1]))
    entries: list[dict[str, Any]] = []
    for i, (vid, xy) in enumerate(parsed):
        base = mission.victims[i] if i < len(mission.victims) else mission.victims[0]
        entry = base.model_dump(mode="python")
        own = base.id if i < len(mission.victims) else None
        entry.update(id=vid or own or f"phone-{i + 1}", position=(float(xy[0]), float(xy[1])))
        entries.append(entry)
    return _placed(mission, specs, lambda: mission.with_changes(victims=tuple(entries)))


def _placed(mission: Mission, specs: list[str], place: Any) -> Mission:
    try:
        placed: Mission = place()
    except MissionError as exc:
        m = re.match(r"victims?\[?(\d*)\]?", exc.key)
        i = int(m.group(1)) if m and m.group(1) else 0
        raise ValueError(f"--victim {specs[min(i, len(specs) - 1)]}: {exc.problem}") from exc
    return placed
