"""The summary table of a SIL flight and its figures as JSON (docs/DESIGN.md section 9).

Several victims (a truth with ids, or several `--victim`): each declaration is judged on the
victim it names (`companion.sil.verdict`); the table has a row per victim and the false finds
per id, and the exit status is 0 only when every victim was found and no declaration was
false.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from companion.sil.picture import truth_trajectory
from companion.sil.stack import Stack
from companion.sil.verdict import PhonesVerdict, judge_phones
from companion.sil.watch import wall_penetrations

__all__ = ["Judged", "judge", "print_summary"]


class FlownPath(Protocol):
    """Where the drone really went: `PoseWatcher` (fake-autopilot's ground truth on Zenoh) or
    `SitlTelemetry` (a real SITL's LOCAL_POSITION_NED)."""

    def xy(self) -> np.ndarray: ...


@dataclass(frozen=True)
class Judged:
    """A SIL flight judged on the truth (docs/DESIGN.md section 9), plan metres."""

    outcome: str
    """found, false_find, or the flight's own outcome (not_found, aborted, failed)."""
    success: bool
    error_m: float | None
    """Horizontal distance of the declared position from the true victim (None: none)."""


def judge(flight: dict[str, Any], victim_xy: tuple[float, float],
          found_radius_m: float) -> Judged:
    """Found means declared within `found_radius_m` (horizontal) of the victim; a declaration
    farther away is a false find."""
    est = flight.get("estimate_xy")
    err = None if not est else math.hypot(est[0] - victim_xy[0], est[1] - victim_xy[1])
    outcome = str(flight.get("outcome"))
    if outcome == "found" and (err is None or err > found_radius_m):
        return Judged("false_find", False, err)
    return Judged(outcome, outcome == "found", err)


def print_summary(args: argparse.Namespace, mission: Any, stack: Stack, watcher: FlownPath,
                  code: int, wall_s: float) -> int:
    """Print the table (and write `--json`) for `mission`, whose victim is the truth; the exit
    status: the companion's, or 1 for a false find."""
    from companion.evaluation.metrics import spl

    try:
        flight = json.loads((stack.run_dir / "flight.json").read_text())
    except (OSError, ValueError):
        flight = {"outcome": "failed", "reason": "no flight summary (see companion.log)"}
    xy = watcher.xy()
    pen = wall_penetrations(mission, xy)
    sitl = stack.autopilot != "fake-autopilot"
    vx, vy = mission.victim_xy()
    radius = float(mission.search.found_radius_m)
    phones = judge_phones(flight.get("declarations") or [], _truth_victims(mission), radius,
                          unnamed=mission.one_victim_form)
    several = not mission.one_victim_form
    verdict = judge(flight, (vx, vy), radius) if not several else \
        _judge_several(flight, phones)
    if verdict.outcome == "false_find" or (several and not phones.success):
        code = code or 1
    shortest = _shortest_m(mission, unknown=bool(stack.victims) or stack.searcher is not None,
                           several=several)
    success = verdict.success
    path_m = float(flight.get("path_m", 0.0))
    est = flight.get("estimate_xy")
    err = verdict.error_m
    lat = flight.get("latency_ms") or {}
    dec = flight.get("decide_ms") or {}
    outcome = f"{flight.get('outcome')} ({flight.get('reason', '')})"
    if verdict.outcome == "false_find":
        outcome = (f"false_find: declared {err:.2f} m from the victim (found radius "
                   f"{radius:g} m)" if err is not None else "false_find: no position declared")
    ap_stats = _autopilot_stats(stack.run_dir / "autopilot.log")
    picture = truth_trajectory(stack.mission_path, stack.run_dir, flight, (vx, vy), xy,
                               f"{stack.backend} x {stack.personality}",
                               victims=_truth_victims(mission) if several else ())
    what = "tour through every victim's disc" if several else "shortest"
    victim_rows = _victim_rows(phones) if several else [
        ("victim estimate", "-" if not est else
         f"({est[0]:.2f}, {est[1]:.2f}) m, {err:.2f} m from the victim at ({vx:g}, {vy:g})")]
    rows = [
        ("mission", f"{mission.name} ({args.mission})"),
        ("autopilot x backend", f"ArduCopter SITL (real time) x {stack.backend}" if sitl else
         f"{stack.personality} x {stack.backend}, speed {stack.speed:g}"),
        ("outcome", outcome),
        ("steps", flight.get("steps")),
        ("path flown", f"{path_m:.2f} m ({what} {shortest:.2f} m, "
                       f"ratio {path_m / shortest:.3f})" if success and shortest > 0 else
         f"{path_m:.2f} m"),
        ("SPL", f"{spl(success, shortest, path_m):.3f}"),
        *victim_rows,
        ("RSS at the end", _rss_at_end(flight)),
        ("wall blocks", flight.get("wall_blocks")),
        ("wall penetrations", f"{pen} (checked on {len(xy)} ground-truth poses)") if not sitl else
        ("wall crossings", f"{pen} (the SITL's own path, {len(xy)} LOCAL_POSITION_NED; it does "
                           "not know the walls)"),
        ("search time", f"{flight.get('search_wall_s', 0):.1f} s wall, "
                        f"{flight.get('search_sim_s') or 0:.1f} s sim"),
        ("stack wall time", f"{wall_s:.1f} s (companion start to exit)"),
        ("control latency", "-" if not lat else
         f"median {lat['median']:.2f} ms, p99 {lat['p99']:.2f} ms (RSS sample in -> "
         f"setpoint on the wire, n={lat['n']})"),
        ("decision time", "-" if not dec else
         f"median {dec['median']:.3f} ms, max {dec['max']:.3f} ms per step (n={dec['n']})"),
        ("failsafes", ", ".join(flight.get("failsafes") or []) or "none"),
        ("autopilot", "-" if not ap_stats else
         f"wall hits {ap_stats.get('wall_hits')}, sim {ap_stats.get('sim_s')} s"),
        ("battery", _battery_line(flight, ap_stats, xy, mission.uav.start)),
        ("flown", _flown(stack)),
        ("logs", str(stack.run_dir)),
        ("trajectory", "-" if picture is None else f"{picture} (with the true victim)"),
        ("flight record", flight.get("flight_mcap") or "-"),
    ]
    width = max(len(k) for k, _ in rows)
    print("\n" + "-" * 78)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    print("-" * 78)
    print(f"companion sil: exit {code}")
    if args.json:
        per_start = {
            "method": "q_policy_sil" if stack.searcher is None else f"{stack.searcher}_sil",
            "start_xy": list(mission.uav.start), "victim_xy": [vx, vy],
            "success": success, "outcome": verdict.outcome,
            "false_find": verdict.outcome == "false_find",
            "steps": flight.get("steps"), "path_m": path_m, "shortest_m": shortest,
            "ratio": path_m / shortest if success and shortest > 0 else None,
            "spl": spl(success, shortest, path_m), "wall_blocks": flight.get("wall_blocks"),
            "wall_penetrations": pen, "flight_time_s": flight.get("search_sim_s"),
            "compute_s": _decide_s(stack.run_dir), "wall_s": flight.get("search_wall_s"),
            "estimate_xy": est, "estimate_error_m": err, "latency_ms": lat,
            "decide_ms": dec, "cells": flight.get("cells"), "path_xy": flight.get("path_xy"),
            "failsafes": flight.get("failsafes"),
            "victims": [v.json() for v in phones.victims],
            "false_finds": dict(phones.false_finds),
            **_battery_figures(flight, ap_stats, xy, mission.uav.start),
        }
        figures: dict[str, Any] = {"success_rate": 1.0 if success else 0.0,
                                   "false_find_rate": 1.0 if per_start["false_find"] else 0.0,
                                   "mean_ratio": per_start["ratio"], "spl": per_start["spl"],
                                   "wall_penetrations": pen,
                                   "out_of_battery": per_start["out_of_battery"]}
        if several:
            figures.update(phones.figures(), tour_ratio=per_start["ratio"], tour_m=shortest)
        if sitl:  # the flown path is the SITL's LOCAL_POSITION_NED; walls are ours only
            figures.update(wall_crossings=pen, positions_checked=len(xy))
        out = {"mission": {"name": mission.name, "sha256": mission.sha256},
               "personality": stack.personality, "backend": stack.backend,
               "speed": stack.speed, "per_start": [per_start], "summary": figures,
               "autopilot": stack.autopilot, "run_dir": str(stack.run_dir), "exit_code": code}
        if stack.secure is not None:
            out["secure"] = stack.secure.ground_info()
        Path(args.json).write_text(json.dumps(out, indent=2))
    return code


def _battery_figures(flight: dict[str, Any], ap_stats: dict[str, Any] | None, xy: np.ndarray,
                     home: Any) -> dict[str, Any]:
    """The battery of one flight: the companion's return, the autopilot's own count of an
    empty battery in the air (`out_of_battery`, must be 0), where it landed (m from home)."""
    battery = flight.get("battery") or {}
    stats = ap_stats or {}
    landed_m = None if len(xy) == 0 else \
        round(math.hypot(xy[-1][0] - home[0], xy[-1][1] - home[1]), 3)
    return {"returned_low_battery": bool(battery.get("returned_low_battery")),
            "battery_landed_pct": battery.get("landed_pct"),
            "battery_left_pct": stats.get("battery_pct"),
            "battery_failsafe": stats.get("battery_failsafe"),
            "out_of_battery": int(stats.get("out_of_battery_in_air") or 0),
            "landed_from_home_m": landed_m}


def _battery_line(flight: dict[str, Any], ap_stats: dict[str, Any] | None, xy: np.ndarray,
                  home: Any) -> str:
    f = _battery_figures(flight, ap_stats, xy, home)
    left = f["battery_left_pct"]
    line = "-" if left is None else f"{left:.1f} % left at the end"
    if f["returned_low_battery"]:
        line += f", returned low ({(flight.get('battery') or {}).get('level_at_return_pct')} %)"
    if f["landed_from_home_m"] is not None:
        line += f", landed {f['landed_from_home_m']:.2f} m from home"
    if f["battery_failsafe"] not in (None, "none"):
        line += f", autopilot battery failsafe: {f['battery_failsafe']}"
    return line + f"; out of battery in the air: {f['out_of_battery']}"


def _rss_at_end(flight: dict[str, Any]) -> str:
    """The last reading, and whether the found threshold is what declared the find: a
    searcher declares by its own rule (its `reason`), not by this reading."""
    rss = flight.get("rss_dbm")
    level = "no signal" if rss is None else f"{rss:.2f} dBm"
    if flight.get("searcher") and flight.get("outcome") == "found":
        return f"{level} (declared by the {flight['searcher']} searcher's rule: " \
               f"{flight.get('reason', '?')})"
    threshold = flight.get("threshold_dbm")
    if rss is None or not isinstance(threshold, int | float) or not math.isfinite(threshold):
        return level
    return f"{level} (found threshold {threshold:.2f} dBm)"


def _flown(stack: Stack) -> str:
    what = []
    if stack.searcher is not None:
        what.append(f"searcher {stack.searcher}")
    if stack.policy_path is not None:
        what.append(f"policy {stack.policy_path}")
    return ", ".join(what) or "-"


def _truth_victims(mission: Any) -> list[tuple[str, tuple[float, float]]]:
    """The truth's victims: (id, (x, y)) in the mission's order (`phone-1` for an unnamed one)."""
    return [(vid, (float(v.position[0]), float(v.position[1])))
            for vid, v in zip(mission.victim_ids(), mission.victims, strict=True)]


def _judge_several(flight: dict[str, Any], phones: PhonesVerdict) -> Judged:
    """The flight's outcome for several victims: found (all, and no false declaration),
    false_find, missed (the search ended as found with a victim never declared), or the
    flight's own outcome."""
    if phones.success:
        return Judged("found", True, None)
    if phones.false_finds:
        return Judged("false_find", False, None)
    outcome = str(flight.get("outcome"))
    return Judged("missed" if outcome == "found" else outcome, False, None)


def _victim_rows(phones: PhonesVerdict) -> list[tuple[str, str]]:
    """A row per victim (found / false / missed, the distance to the truth), the false finds."""
    rows = []
    for v in phones.victims:
        truth = f"({v.victim_xy[0]:g}, {v.victim_xy[1]:g})"
        if v.declared_xy is None:
            text = f"missed: never declared (the victim at {truth})"
        else:
            text = (f"{v.outcome}: declared at ({v.declared_xy[0]:.2f}, {v.declared_xy[1]:.2f}) "
                    f"after {v.steps} steps, {v.distance_m:.2f} m from the victim at {truth}")
        rows.append((f"victim {v.tx_id}", text))
    rows.append(("false finds", ", ".join(f"{i} {n}" for i, n in sorted(
        phones.false_finds.items())) or "none"))
    return rows


def _shortest_m(mission: Any, *, unknown: bool, several: bool = False) -> float:
    """The shortest collision-free path from the start (m): to the nearest cell that counts as
    found (the paper's cell policies), or, for a victim the search does not know, to the
    nearest free cell within `found_radius_m` of the true victim (success is judged there);
    for several victims, the shortest tour from the start through every victim's disc."""
    if several:
        return _tour_m(mission)
    if not unknown:
        from companion.training.world import SimWorld

        world = SimWorld.build(mission)
        return float(world.shortest_m[world.mission_start])
    import numpy as np

    from companion.search.plan import KnownPlan

    plan = KnownPlan.of(mission)
    vx, vy = mission.victim_xy()
    near = np.hypot(plan.xy[:, 0] - vx, plan.xy[:, 1] - vy) <= mission.search.found_radius_m
    return float(plan.path_m(near)[plan.start_cell])


def _decide_s(run_dir: Path) -> float:
    """Seconds the companion spent deciding (policy steps), from its flight log."""
    total = 0.0
    for log in run_dir.glob("*/flight.jsonl"):
        for line in log.read_text().splitlines():
            with contextlib.suppress(ValueError):
                rec = json.loads(line)
                if rec.get("kind") == "step":
                    total += float(rec.get("decide_ms", 0.0)) / 1e3
    return total


def _autopilot_stats(log: Path) -> dict[str, Any] | None:
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        if "stopped:" in line:
            with contextlib.suppress(ValueError):
                return dict(json.loads(line.split("stopped:", 1)[1]))
    return None


def _tour_m(mission: Any) -> float:
    """The shortest tour from the start entering every victim's found disc (free cells within
    `found_radius_m`), `companion.evaluation.tour` (exact for up to 6 victims)."""
    from companion.evaluation.tour import shortest_tour_m
    from companion.search.plan import KnownPlan

    plan = KnownPlan.of(mission)
    r = mission.search.found_radius_m
    discs = [plan.free & (np.hypot(plan.xy[:, 0] - x, plan.xy[:, 1] - y) <= r + 1e-9)
             for _, (x, y) in _truth_victims(mission)]
    return float(shortest_tour_m(plan, plan.start_cell, discs).length_m)
