"""The flight's record: the flight log (JSON lines), and the status, events and telemetry sent to
the ground over MQTT, with the vehicle's position built in one place (`PlanFix`).

Every status change and every event goes to both: the flight log keeps what the broker may never
have received. Flight-log records are `{"t": wall s since start, "kind": ..., ...}`; kinds:
`status`, `event`, `position_control`, `step`, `land`, `hover`, `rss_dropped`, `end`.
Beside the flight log, `flight.mcap` (`McapLog`) holds the same lines on its channels and the
pose, the vehicle's MAVLink state and the belief snapshots; the belief also goes to the ground
(`sar/<uav>/belief`), at most once per `belief_period_s`.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from companion.flight.belief_grid import belief_grid, mass_near
from companion.flight.link import Link
from companion.flight.mcap_log import McapLog
from companion.flight.mqtt import Reporter
from companion.flight.result import Tally
from companion.policy import GridMeta

__all__ = ["FlightRecorder", "PlanFix"]


@dataclass(frozen=True)
class PlanFix:
    """Where the vehicle is: plan frame metres, `z` up from the take-off floor."""

    x: float
    y: float
    z: float

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)

    def json(self) -> dict[str, float]:
        """`{"x", "y", "z"}` in metres, to the millimetre (status and telemetry)."""
        return {"x": round(self.x, 3), "y": round(self.y, 3), "z": round(self.z, 3)}

    def xy_json(self) -> dict[str, float]:
        """`{"x", "y"}` (the victim's estimated position)."""
        return {"x": round(self.x, 3), "y": round(self.y, 3)}

    def xy_list(self) -> list[float]:
        """`[x, y]` (where a wall stopped the drone)."""
        return [round(self.x, 3), round(self.y, 3)]


class FlightRecorder:
    """Writes the flight log and reports to the ground; never waits on the broker."""

    def __init__(self, *, reporter: Reporter, link: Link, grid: GridMeta, tally: Tally,
                 log_path: Path | None, belief_period_s: float = 1.0,
                 logger: logging.Logger | None = None, near_m: float = 2.0) -> None:
        self._log = logger
        """Where each step's progress line goes (INFO), if given."""
        self._target: tuple[float, float] | None = None
        self._near_m = near_m
        """The radius of the belief mass a progress line gives (`search.found_radius_m`)."""
        self._near_mass: float | None = None
        self.last_belief: dict[str, Any] | None = None
        """The last belief snapshot sent (`BeliefGrid.json`), for the trajectory PNG."""
        self._reporter = reporter
        self._link = link
        self._grid = grid
        self._tally = tally
        self.log_path = log_path
        self._fh: IO[str] | None = open(log_path, "w", encoding="utf-8") \
            if log_path else None  # noqa: SIM115 - closed in close()
        self._t0 = time.monotonic()
        self.mcap_path = None if log_path is None else log_path.with_suffix(".mcap")
        """`flight.mcap` beside the flight log (None when there is no flight log)."""
        self._mcap = None if self.mcap_path is None else \
            McapLog(self.mcap_path, t0_unix_ns=time.time_ns())
        self._belief_period_s = belief_period_s
        self._belief_mono = -math.inf
        self._belief_source: object | None = None
        self._belief_skipped = False
        self.state = "connecting"

    @property
    def elapsed_s(self) -> float:
        """Wall seconds since the flight began."""
        return time.monotonic() - self._t0

    def fix(self) -> PlanFix | None:
        """The vehicle's last position in the plan frame, None before the first one."""
        p = self._link.position
        if p is None:
            return None
        x, y = self._grid.plan_of_ned(p.north_m, p.east_m)
        return PlanFix(x, y, -p.down_m)

    def record(self, kind: str, **fields: Any) -> None:
        """One line of the flight log (JSON lines; wall time since start in `t`); a step also
        gets a progress line in the log."""
        if kind == "step" and self._log is not None:
            self._log.info("%s", self._progress(fields))
        if self._fh is not None:
            t = self.elapsed_s
            line = {"t": round(t, 4), "kind": kind, **fields}
            self._fh.write(json.dumps(line, default=_jsonable) + "\n")
            self._fh.flush()
            if self._mcap is not None:
                self._mcap.line(t, line)

    def set_state(self, state: str) -> None:
        """A new state: reported as the retained status and recorded."""
        self.state = state
        self.report_status()
        self.record("status", state=state)

    def report_status(self) -> None:
        """The current state again, with the position, last reading and steps as they are now."""
        fix = self.fix()
        self._reporter.status(self.state, position=None if fix is None else fix.json(),
                              rss_dbm=self._tally.last_rss_dbm,
                              steps=self._tally.progress.steps, battery=self.battery())

    def battery(self) -> dict[str, float | None] | None:
        """The last battery reading believed (pct, voltage_v, current_a), None before one."""
        reading = self._link.state.battery
        return None if reading is None else reading.json()

    def event(self, kind: str, **fields: Any) -> None:
        """An event to the ground (kept until the broker has it) and to the flight log."""
        body = self._reporter.event(kind, **fields)
        self.record("event", **body)

    def belief(self, searcher: object, *, force: bool = False) -> None:
        """The searcher's posterior (if it shows one, `belief_grid`) to the ground and the
        MCAP record; at most once per `belief_period_s` unless `force`d (the skipped ones are
        sent by `close`, so the record ends on the final belief)."""
        now = time.monotonic()
        self._belief_source = searcher
        fix = self.fix()
        if fix is not None and not force:
            self._near_mass = mass_near(searcher, fix.x, fix.y, self._near_m)
        if not force and now - self._belief_mono < self._belief_period_s:
            self._belief_skipped = True
            return
        snapshot = belief_grid(searcher, self._grid)
        if snapshot is None:
            return
        self._belief_mono = now
        self._belief_skipped = False
        self._target = snapshot.target_xy
        body = snapshot.json()
        self.last_belief = body
        self._reporter.belief(**body)
        if self._mcap is not None:
            self._mcap.belief(self.elapsed_s, body)

    def final_belief(self) -> dict[str, Any] | None:
        """The belief as the search left it (sent now if the throttle had held it back)."""
        if self._belief_skipped and self._belief_source is not None:
            self.belief(self._belief_source, force=True)
        return self.last_belief

    async def telemetry(self, period_s: float = 1.0, pose_period_s: float = 0.2) -> None:
        """Until cancelled: telemetry every `period_s` (plan position, heading, last RSS,
        state) and the MAVLink state to the MCAP record; the pose to it every
        `pose_period_s`."""
        ticks = max(1, round(period_s / pose_period_s))
        n = 0
        while True:
            fix = self.fix()
            heading = self._link.state.yaw_deg
            if fix is not None and self._mcap is not None:
                self._mcap.pose(self.elapsed_s, fix.x, fix.y, fix.z, heading)
            if n % ticks == 0:
                if fix is not None:
                    self._reporter.telemetry(**fix.json(), heading_deg=heading,
                                             rss_dbm=self._tally.last_rss_dbm,
                                             state=self.state, battery=self.battery())
                if self._mcap is not None:
                    self._mcap.write("/mavlink", self.elapsed_s, self._mavlink_state())
            n += 1
            await asyncio.sleep(pose_period_s)

    def _progress(self, step: dict[str, Any]) -> str:
        """`step 12 at (5.00, 6.00) m heading 0 deg, -60.12 dBm: N -> arrived, belief within 2 m
        0.31, belief's target (38.0, 27.0) m`, in plan metres (the belief's parts for a searcher
        that shows one: its posterior mass near the drone at the decision, and its target)."""
        xy = step.get("xy") or ["?", "?"]
        rss = step.get("rss_dbm")
        heading = self._link.state.yaw_deg
        line = (f"step {step.get('step')} at ({_m(xy[0])}, {_m(xy[1])}) m heading "
                f"{'?' if heading is None else f'{heading:.0f}'} deg, "
                f"{'no signal' if rss is None else f'{rss:.2f} dBm'}: {step.get('action')} -> "
                f"{step.get('outcome')}")
        if self._near_mass is not None:
            line += f", belief within {self._near_m:g} m {self._near_mass:.2f}"
        if self._target is not None:
            line += f", belief's target ({self._target[0]:.1f}, {self._target[1]:.1f}) m"
        return line

    def _mavlink_state(self) -> dict[str, Any]:
        st = self._link.state
        age = self._link.heartbeat_age_s()
        return {"armed": st.armed, "custom_mode": st.custom_mode,
                "system_status": st.system_status, "landed_state": st.landed_state,
                "autopilot": st.autopilot, "yaw_deg": st.yaw_deg,
                "heartbeat_age_s": round(age, 3) if math.isfinite(age) else None}

    def close(self) -> None:
        self.final_belief()
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        if self._mcap is not None:
            self._mcap.close()
            self._mcap = None


def _m(value: Any) -> str:
    return f"{value:.2f}" if isinstance(value, int | float) else str(value)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return str(value)
