"""The flight: connect, take off, search by RSS, report, finish; with the failsafes.

`Flight.run()` owns everything for one flight in one event loop: the MAVLink link, the Zenoh
RSS input, the MQTT reporter, the flight log. The search itself runs as a task that can be
cancelled and started again from wherever the drone is (its progress lives on the `Flight`), so
that a supervisor can interrupt it:

- operator commands on `sar/<uav>/cmd`: `abort` (stop the search, land where it is), `land`,
  `rtl`;
- autopilot link lost (no heartbeat for `link_timeout_s`): stop putting setpoints on the wire,
  wait for the link to come back, then resume (re-arming and taking off again if the autopilot
  restarted on the ground) or, after `link_resume_s`, give the search up and land when it can;
- RSS silent after an arrival for `rss_timeout_s`: hold position; resume when samples return,
  land after `rss_land_s`.

All durations are wall-clock seconds (the autopilot may run its physics faster).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from companion.flight.link import Link, LinkError
from companion.flight.mission_file import FlightMission
from companion.flight.motion import MoveMonitor
from companion.flight.mqtt import Reporter
from companion.flight.rss import RssInput, RssSilent
from companion.flight.search import (
    Decision,
    LoopDetector,
    SearchLimits,
    SearchProgress,
    next_decision,
)
from companion.policy import Observation, Policy

__all__ = ["Flight", "FlightOptions", "FlightResult"]

Outcome = Literal["found", "not_found", "aborted", "failed"]


@dataclass(frozen=True)
class FlightOptions:
    """Tunables of one flight (metres, m/s, wall-clock seconds)."""

    altitude_m: float = 1.5
    """Search altitude above the take-off point."""
    max_steps: int = 500
    """Step budget: moves flown before the search gives up."""
    samples_per_step: int = 1
    """Fresh RSS samples averaged (in mW) after each arrival."""
    on_found: Literal["hover", "land", "rtl"] = "land"
    """What the drone does once the victim is found."""
    hover_s: float = 5.0
    """With on_found hover: how long to hover before landing (an operator may land or rtl)."""
    seed: int = 0
    """Seed of the random replacement of a move a wall stopped."""
    arrival_tol_m: float = 0.05
    """Horizontal distance to the setpoint that counts as arrived."""
    yaw_tol_deg: float = 3.0
    """Heading error that counts as arrived (a directional reading needs the right heading)."""
    move_timeout_s: float = 30.0
    """A move that neither arrives nor stops within this long fails the flight."""
    connect_timeout_s: float = 15.0
    """Wait this long for the autopilot's heartbeat."""
    prepare_timeout_s: float = 60.0
    """Health, arming, take-off and the switch to position control, each."""
    rss_timeout_s: float = 2.0
    """No fresh RSS sample this long after an arrival: hold position (failsafe)."""
    rss_land_s: float = 10.0
    """Still no RSS this long after the hold began: land and end the flight."""
    link_timeout_s: float = 3.0
    """No autopilot heartbeat this long: the link is lost (MAVSDK's own limit is 3 s)."""
    link_resume_s: float = 30.0
    """The link back within this long: resume the search; later: land when it is back."""
    land_timeout_s: float = 60.0
    """Wait this long for a landing or a return to finish."""
    mqtt_flush_s: float = 5.0
    """At the end, wait this long for queued events to reach the broker."""


@dataclass
class FlightResult:
    """How the flight ended and its figures (plan frame metres, dBm, wall seconds)."""

    outcome: Outcome
    reason: str
    steps: int = 0
    path_m: float = 0.0
    wall_blocks: int = 0
    cells: list[tuple[int, int]] = field(default_factory=list)
    estimate_xy: tuple[float, float] | None = None
    rss_dbm: float | None = None
    threshold_dbm: float = math.nan
    search_wall_s: float = 0.0
    search_sim_s: float | None = None
    flight_wall_s: float = 0.0
    latencies_ms: list[float] = field(default_factory=list)
    failsafes: list[str] = field(default_factory=list)
    events_undelivered: int = 0
    flight_log: str | None = None
    tlog: str | None = None
    plot: str | None = None

    @property
    def exit_code(self) -> int:
        return 0 if self.outcome == "found" else 1

    def summary(self) -> dict[str, Any]:
        lat = np.array(self.latencies_ms) if self.latencies_ms else None
        out = asdict(self)
        out.pop("latencies_ms")
        out["cells"] = [list(c) for c in self.cells]
        if lat is not None:
            out["latency_ms"] = {"median": float(np.median(lat)),
                                 "p99": float(np.percentile(lat, 99)), "n": int(lat.size)}
        return out


class _Ended(Exception):
    """The search ended inside a failsafe; carries the flight's result."""

    def __init__(self, result: FlightResult) -> None:
        self.result = result
        super().__init__(result.reason)


class Flight:
    """One flight of a policy over a link, with RSS from Zenoh and reports to MQTT."""

    def __init__(self, *, policy: Policy, link: Link, rss: RssInput, reporter: Reporter,
                 options: FlightOptions, logger: logging.Logger, log_path: Path | None = None,
                 mission: FlightMission | None = None) -> None:
        self.policy = policy
        self.link = link
        self.rss = rss
        self.reporter = reporter
        self.opt = options
        self.log = logger
        self.mission = mission
        self.grid = policy.grid
        self.limits = SearchLimits(policy.meta.threshold_dbm, options.max_steps)
        self.rng = np.random.default_rng(options.seed)
        self.progress = SearchProgress()
        self.loops = LoopDetector()
        self.cells: list[tuple[int, int]] = []
        self.trace_xy: list[tuple[float, float]] = []
        self.latencies_ms: list[float] = []
        self.failsafes: list[str] = []
        self.state_name = "connecting"
        self.signalled = False
        self.last_rss: float | None = None
        self.last_rss_t: float | None = None
        self._first_rss_t: float | None = None
        self._search_t0: float | None = None
        self._t0 = time.monotonic()
        self._log_fh = open(log_path, "w", encoding="utf-8") if log_path else None  # noqa: SIM115
        self.log_path = log_path
        self._finishing = False
        self._arrival_boot_s: float | None = None
        self._clock_shared: bool | None = None

    # -- records ------------------------------------------------------------------------------

    def record(self, kind: str, **fields: Any) -> None:
        """One line of the flight log (JSON lines; wall time since start in `t`)."""
        if self._log_fh is not None:
            line = {"t": round(time.monotonic() - self._t0, 4), "kind": kind, **fields}
            self._log_fh.write(json.dumps(line, default=_jsonable) + "\n")
            self._log_fh.flush()

    def plan_xy(self) -> tuple[float, float] | None:
        p = self.link.position
        if p is None:
            return None
        return self.grid.plan_of_ned(p.north_m, p.east_m)

    def set_state(self, state: str) -> None:
        self.state_name = state
        xy = self.plan_xy()
        p = self.link.position
        self.reporter.status(
            state, position=None if xy is None or p is None else
            {"x": round(xy[0], 3), "y": round(xy[1], 3), "z": round(-p.down_m, 3)},
            rss_dbm=self.last_rss, steps=self.progress.steps)
        self.record("status", state=state)

    def event(self, kind: str, **fields: Any) -> None:
        body = self.reporter.event(kind, **fields)
        self.record("event", **body)

    # -- the whole flight ----------------------------------------------------------------------

    async def run(self) -> FlightResult:
        telemetry = asyncio.create_task(self._telemetry(), name="telemetry")
        try:
            result = await self._run()
        except LinkError as exc:
            self.log.error("flight failed: %s", exc)
            self.event("failsafe", reason="link_error", detail=str(exc))
            result = self._result("failed", str(exc))
        except Exception as exc:  # a bug must not leave the vehicle flying without a plan
            self.log.exception("flight failed on an internal error; landing")
            self.event("failsafe", reason="internal_error", action="land",
                       detail=f"{type(exc).__name__}: {exc}")
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.link.land(), 5.0)
            result = self._result("failed", f"internal error: {type(exc).__name__}: {exc}")
        finally:
            telemetry.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await telemetry
        result.flight_wall_s = time.monotonic() - self._t0
        if not await self.reporter.flush(self.opt.mqtt_flush_s):
            self.log.warning("MQTT: %d event(s) not delivered (broker unreachable); they are "
                             "in the flight log", self.reporter.pending_events)
        result.events_undelivered = self.reporter.pending_events
        self.record("end", **result.summary())
        if self._log_fh is not None:
            self._log_fh.close()
            self._log_fh = None
        return result

    async def _run(self) -> FlightResult:
        self.set_state("connecting")
        await self.link.wait_vehicle(self.opt.connect_timeout_s)
        self.log.info("autopilot found: %s personality, backend %s",
                      self.link.state.personality, self.link.name)
        await self._take_off()
        self._search_t0 = time.monotonic()
        self.set_state("searching")
        while True:
            outcome = await self._supervise()
            if outcome is not None:
                return outcome

    async def _take_off(self) -> None:
        o = self.opt
        await self.link.wait_healthy(o.prepare_timeout_s)
        await self.link.arm_and_takeoff(o.altitude_m, o.prepare_timeout_s)
        self.set_state("armed")
        n, e = self._nearest_centre_ned()
        await self.link.start_position_control(n, e, -o.altitude_m, self._yaw_now(),
                                               o.prepare_timeout_s)
        self.record("position_control", backend=self.link.name,
                    personality=self.link.state.personality)

    def _yaw_now(self) -> float:
        yaw = self.link.state.yaw_deg
        return 0.0 if yaw is None else yaw

    def _nearest_centre_ned(self) -> tuple[float, float]:
        p = self.link.position
        if p is None:
            return (0.0, 0.0)
        state = self.policy.encoder.encode(Observation(p.north_m, p.east_m))
        return self.grid.center_ned(state)

    # -- supervision ---------------------------------------------------------------------------

    async def _supervise(self) -> FlightResult | None:
        """Run the search until it ends or something interrupts it; None: search again."""
        search = asyncio.create_task(self._search(), name="search")
        command = asyncio.create_task(self.reporter.commands.get(), name="command")
        watchdog = asyncio.create_task(self._link_watchdog(), name="link-watchdog")
        try:
            done, _ = await asyncio.wait({search, command, watchdog},
                                         return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in (command, watchdog):
                if not task.done():
                    task.cancel()
        if search in done:
            return search.result()
        if self._finishing:
            # Landing, returning or hovering after the search: that is not interrupted. A
            # command goes back to the queue for the hover to read; a lost link shows as a
            # landing that does not finish.
            if command in done:
                self.reporter.commands.put_nowait(command.result())
            return await search
        search.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await search
        if command in done:
            return await self._operator(command.result())
        return await self._link_lost()

    async def _link_watchdog(self) -> None:
        while self.link.heartbeat_age_s() < self.opt.link_timeout_s:
            await asyncio.sleep(0.1)

    async def _operator(self, cmd: str) -> FlightResult:
        self.log.warning("operator %s: ending the search", cmd)
        self.event("operator", command=cmd, steps=self.progress.steps)
        if cmd == "rtl":
            await self._finish_rtl()
            return self._result("aborted", "operator rtl")
        await self._finish_land()
        return self._result("aborted", f"operator {cmd}")

    async def _link_lost(self) -> FlightResult | None:
        o = self.opt
        self.link.pause_setpoints(True)
        held_before = self.link.wire.dropped_setpoints
        self.failsafes.append("link_lost")
        self.log.error("autopilot link lost (no heartbeat for %.1f s): setpoints stopped, "
                       "waiting up to %.0f s for it to come back", o.link_timeout_s,
                       o.link_resume_s)
        self.event("failsafe", reason="link_lost", action="stop_setpoints",
                   steps=self.progress.steps)
        self.set_state("failsafe")
        try:
            await self.link.wire.wait_for(lambda: self.link.heartbeat_age_s() < 1.0,
                                          o.link_resume_s, "the autopilot link")
        except TimeoutError:
            self.log.error("the link did not come back within %.0f s: search given up",
                           o.link_resume_s)
            self.event("failsafe", reason="link_not_restored", action="land_when_back")
            with contextlib.suppress(TimeoutError):
                await self.link.wire.wait_for(lambda: self.link.heartbeat_age_s() < 1.0,
                                              o.land_timeout_s, "the autopilot link")
                self.link.pause_setpoints(False)
                await self._finish_land()
            return self._result("failed", "autopilot link lost")
        st = self.link.state
        restarted = not st.armed
        self._clock_shared = None  # a restarted autopilot's clock starts again
        self.log.warning("autopilot link back (%s); resuming the search",
                         "vehicle restarted on the ground" if restarted else "still flying")
        self.link.pause_setpoints(False)
        held = self.link.wire.dropped_setpoints - held_before
        self.log.info("%d setpoint(s) held back while the link was down", held)
        if restarted:
            await self._take_off()
        elif not self.link.position_control_active():
            n, e = self._nearest_centre_ned()
            await self.link.start_position_control(n, e, -o.altitude_m, self._yaw_now(),
                                                   o.prepare_timeout_s)
        self.event("failsafe", reason="link_restored", action="resume",
                   restarted=restarted, setpoints_held=held, steps=self.progress.steps)
        self.set_state("searching")
        return None

    # -- the search ----------------------------------------------------------------------------

    async def _search(self) -> FlightResult:
        try:
            return await self._search_loop()
        except _Ended as ended:
            return ended.result

    async def _search_loop(self) -> FlightResult:
        o = self.opt
        # Resuming (or starting) between cells: go to the nearest cell centre first.
        n, e = self._nearest_centre_ned()
        if self._horizontal_error(n, e) > o.arrival_tol_m:
            await self._fly_to(n, e, self._yaw_now(), purpose="recentre")
        p0 = self.link.position
        if p0 is not None:
            # A (re)start: the drone may have been moved (an autopilot restart puts it back at
            # the take-off point), which is no loop of the policy's; and the arrival time of a
            # previous autopilot's clock means nothing now.
            self.loops = LoopDetector()
            self.loops.start(self.policy.encoder.encode(Observation(p0.north_m, p0.east_m)))
            self._arrival_boot_s = p0.boot_s
        mark = time.monotonic()
        while True:
            rss_dbm, last = await self._fresh_rss(mark)
            p = self.link.position
            if p is None:
                raise LinkError("telemetry", "no position")
            obs = Observation(p.north_m, p.east_m, rss_dbm, self.link.state.yaw_deg)
            t_dec = time.perf_counter()
            d = next_decision(self.policy, obs, rss_dbm, self.progress, self.limits, self.rng)
            decide_ms = (time.perf_counter() - t_dec) * 1e3
            if d.kind != "move":
                return await self._finish_search(d)
            await self.link.move_to(d.north_m, d.east_m, -o.altitude_m, d.yaw_deg)
            cell = self.grid.cell(d.state)
            step_record = {"step": self.progress.steps + 1, "cell": list(cell),
                           "action": d.action_name, "random": d.random,
                           "rss_dbm": round(rss_dbm, 3), "rss_seq": last.sample.seq,
                           "rss_t": last.sample.t, "target_ned": [d.north_m, d.east_m],
                           "decide_ms": round(decide_ms, 4)}
            outcome = await self._fly_to(d.north_m, d.east_m, d.yaw_deg, purpose="step",
                                         sent=True)
            # The setpoint's first time on the wire is known once it has left (MAVSDK sends
            # from its own thread): sample arrival -> setpoint on the wire.
            wire = self.link.wire_mono
            latency = None if wire is None else (wire - last.received_mono) * 1e3
            if latency is not None:
                self.latencies_ms.append(latency)
            step_record["latency_ms"] = None if latency is None else round(latency, 4)
            if outcome == "arrived":
                self.progress = self.progress.arrived(d.action, self.grid.spacing_m)
                self.cells.append(self.grid.cell(d.target_state))
                looped = self.loops.arrive(d.target_state)
                self.record("step", **step_record, outcome="arrived",
                            path_m=round(self.progress.path_m, 3))
                self.reporter.status("searching", position=self._pos_json(),
                                     rss_dbm=rss_dbm, steps=self.progress.steps)
                if looped:
                    # The cell policy is deterministic: the same cells again, for ever.
                    return await self._finish_search(Decision("loop", d.target_state, rss_dbm))
            else:
                self.progress = self.progress.blocked(d.action)
                self.loops.random_move()
                xy = self.plan_xy()
                self.record("step", **step_record, outcome="wall_blocked",
                            stopped_at=None if xy is None else [round(v, 3) for v in xy])
                self.event("wall_blocked", action=d.action_name, cell=list(cell),
                           stopped_at=None if xy is None else [round(v, 3) for v in xy],
                           steps=self.progress.steps)
                cn, ce = self.grid.center_ned(d.state)
                back = await self._fly_to(cn, ce, d.yaw_deg, purpose="back")
                if back != "arrived":
                    raise LinkError("search", "could not return to the cell after a wall block")
            mark = time.monotonic()

    def _pos_json(self) -> dict[str, float] | None:
        xy, p = self.plan_xy(), self.link.position
        if xy is None or p is None:
            return None
        return {"x": round(xy[0], 3), "y": round(xy[1], 3), "z": round(-p.down_m, 3)}

    async def _fresh_rss(self, mark: float) -> tuple[float, Any]:
        """A fresh reading after `mark`; on silence hold, wait, and land after `rss_land_s`."""
        o = self.opt
        try:
            mean, readings = await self.rss.fresh(mark, o.samples_per_step, o.rss_timeout_s,
                                                  self._min_sample_t())
        except RssSilent as exc:
            self.failsafes.append("rss_silent")
            hint = "" if exc.last_mono is not None else (
                f" (is a receiver publishing {self.rss.key} on matching --zenoh endpoints?)")
            self.log.error("RSS silent: %s%s; holding position", exc, hint)
            n, e = self._nearest_centre_ned()
            await self.link.move_to(n, e, -o.altitude_m, self._yaw_now())
            self.event("failsafe", reason="rss_silent", action="hold",
                       steps=self.progress.steps)
            self.set_state("failsafe")
            try:
                mean, readings = await self.rss.fresh(time.monotonic(), o.samples_per_step,
                                                      o.rss_land_s)
            except RssSilent:
                self.log.error("RSS still silent after %.0f s: landing", o.rss_land_s)
                self.event("failsafe", reason="rss_lost", action="land",
                           steps=self.progress.steps)
                await self._finish_land()
                raise _Ended(self._result("failed", "RSS lost")) from None
            self.log.warning("RSS back; resuming the search")
            self.event("failsafe", reason="rss_restored", action="resume",
                       steps=self.progress.steps)
            self.set_state("searching")
        last = readings[-1]
        self.last_rss, self.last_rss_t = mean, last.sample.t
        if self._first_rss_t is None:
            self._first_rss_t = last.sample.t
        return mean, last

    def _min_sample_t(self) -> float | None:
        """The arrival on the autopilot's clock, if the receiver stamps samples on that clock.

        The simulated receiver stamps each sample with the time of the pose it was computed
        at, which is the autopilot's time_boot_ms clock; a receiver with a clock of its own
        (more than 5 s apart) is only held to "arrived after the arrival" on our clock.
        """
        arrival = self._arrival_boot_s
        latest = self.rss.latest
        if arrival is None or not math.isfinite(arrival) or latest is None:
            return None
        if self._clock_shared is None:
            self._clock_shared = abs(latest.sample.t - arrival) < 5.0
            if not self._clock_shared:
                self.log.warning("RSS timestamps (t=%.1f) are not on the autopilot's clock "
                                 "(%.1f s): freshness by arrival time only",
                                 latest.sample.t, arrival)
        return arrival if self._clock_shared else None

    def _horizontal_error(self, north_m: float, east_m: float) -> float:
        p = self.link.position
        return math.inf if p is None else math.hypot(p.north_m - north_m, p.east_m - east_m)

    async def _fly_to(self, north_m: float, east_m: float, yaw_deg: float, *, purpose: str,
                      sent: bool = False) -> Literal["arrived", "blocked"]:
        """Fly to a setpoint; "blocked" when the vehicle stopped short (a wall)."""
        o = self.opt
        if not sent:
            await self.link.move_to(north_m, east_m, -o.altitude_m, yaw_deg)
        t_sent = time.monotonic()
        deadline = t_sent + o.move_timeout_s
        judge = MoveMonitor(north_m, east_m, yaw_deg, arrival_tol_m=o.arrival_tol_m,
                            yaw_tol_deg=o.yaw_tol_deg)
        texts = self.link.wire.statustexts
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise LinkError(purpose, f"no arrival at N {north_m:.2f} E {east_m:.2f} "
                                         f"within {o.move_timeout_s:g} s")
            p = await self.link.next_position(time.monotonic(), remaining)
            self.trace_xy.append(self.grid.plan_of_ned(p.north_m, p.east_m))
            wall = bool(texts) and texts[-1].mono > t_sent and "wall" in texts[-1].text.lower()
            verdict = judge.update(p, self.link.state.yaw_deg, wall)
            if verdict == "arrived":
                self._arrival_boot_s = p.boot_s
            if verdict is not None:
                return verdict

    async def _finish_search(self, d: Decision) -> FlightResult:
        xy = self.plan_xy()
        wall = time.monotonic() - (self._search_t0 or self._t0)
        sim = None if self._first_rss_t is None or self.last_rss_t is None else \
            self.last_rss_t - self._first_rss_t
        if d.kind == "found":
            self._finishing = True
            self.set_state("found")
            self.log.warning("victim found: RSS %.2f dBm >= %.2f dBm at (%.2f, %.2f) after %d "
                             "steps, %.1f m", d.rss_dbm, self.limits.threshold_dbm,
                             *(xy or (math.nan, math.nan)), self.progress.steps,
                             self.progress.path_m)
            self.event("victim_found",
                       position={"x": round(xy[0], 3), "y": round(xy[1], 3)} if xy else None,
                       cell=list(self.grid.cell(d.state)), rss_dbm=round(d.rss_dbm, 3),
                       threshold_dbm=round(self.limits.threshold_dbm, 3),
                       steps=self.progress.steps, path_m=round(self.progress.path_m, 3),
                       wall_blocks=self.progress.wall_blocks, time_s=round(wall, 3),
                       sim_time_s=None if sim is None else round(sim, 3))
            await self._on_found()
            return self._result("found", "RSS at or above the found threshold", xy, d.rss_dbm)
        reason = {"budget": "step budget spent", "loop": "the policy loops (a cell revisited "
                  "with no random move since)"}.get(d.kind, "every move refused here")
        self.log.error("search ended without the victim: %s", reason)
        self.event("search_failed", reason=reason, steps=self.progress.steps,
                   path_m=round(self.progress.path_m, 3))
        await self._finish_land()
        return self._result("not_found", reason, None, d.rss_dbm)

    async def _on_found(self) -> None:
        o = self.opt
        if o.on_found == "hover":
            self.log.info("hovering %.0f s (an operator may land or rtl)", o.hover_s)
            try:
                cmd = await asyncio.wait_for(self.reporter.commands.get(), o.hover_s)
            except TimeoutError:
                cmd = "land"
            if cmd == "rtl":
                await self._finish_rtl()
                return
            await self._finish_land()
        elif o.on_found == "rtl":
            await self._finish_rtl()
        else:
            await self._finish_land()

    async def _finish_land(self) -> None:
        self._finishing = True
        await self.link.land()
        self.record("land")
        await self.link.wait_landed(self.opt.land_timeout_s)
        self.set_state("landed")

    async def _finish_rtl(self) -> None:
        self._finishing = True
        await self.link.return_to_launch()
        self.set_state("returning")
        await self.link.wait_landed(self.opt.land_timeout_s)
        self.set_state("landed")

    def _result(self, outcome: Outcome, reason: str,
                estimate: tuple[float, float] | None = None,
                rss: float | None = None) -> FlightResult:
        wall = 0.0 if self._search_t0 is None else time.monotonic() - self._search_t0
        sim = None if self._first_rss_t is None or self.last_rss_t is None else \
            self.last_rss_t - self._first_rss_t
        return FlightResult(
            outcome=outcome, reason=reason, steps=self.progress.steps,
            path_m=self.progress.path_m, wall_blocks=self.progress.wall_blocks,
            cells=list(self.cells), estimate_xy=estimate, rss_dbm=rss,
            threshold_dbm=self.limits.threshold_dbm, search_wall_s=wall, search_sim_s=sim,
            latencies_ms=list(self.latencies_ms), failsafes=list(self.failsafes),
            flight_log=None if self.log_path is None else str(self.log_path),
            tlog=None if self.link.wire.tlog_path is None else str(self.link.wire.tlog_path))

    async def _telemetry(self) -> None:
        """1 Hz telemetry: plan position, heading, last RSS."""
        while True:
            xy, p = self.plan_xy(), self.link.position
            if xy is not None and p is not None:
                self.reporter.telemetry(x=round(xy[0], 3), y=round(xy[1], 3),
                                        z=round(-p.down_m, 3),
                                        heading_deg=self.link.state.yaw_deg,
                                        rss_dbm=self.last_rss, state=self.state_name)
            await asyncio.sleep(1.0)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return str(value)
