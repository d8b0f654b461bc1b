"""How a flight ended (`FlightResult`) and the running figures it is made of (`Tally`)."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from companion.search.cell import SearchProgress

__all__ = ["FlightResult", "Outcome", "SearchEnded", "Tally"]

Outcome = Literal["found", "not_found", "aborted", "failed"]


@dataclass
class FlightResult:
    """How the flight ended and its figures (plan frame metres, dBm, wall seconds)."""

    outcome: Outcome
    reason: str
    steps: int = 0
    path_m: float = 0.0
    wall_blocks: int = 0
    cells: list[tuple[int, int]] = field(default_factory=list)
    """Grid cells (iy, ix) reached, in order (array indices, for tools that index maps)."""
    path_xy: list[tuple[float, float]] = field(default_factory=list)
    """The flown path as plan (x, y) metres: the cell centre the search began at, then every
    cell centre reached, in order."""
    searcher: str | None = None
    """The searcher flown (`cell` for a cell policy, `greedy`, `q_descent`, ...)."""
    estimate_xy: tuple[float, float] | None = None
    declarations: list[dict[str, Any]] = field(default_factory=list)
    """Every `victim_found` of the flight, in order: `tx_id` (None: a receiver without ids),
    `position` [x, y] (the estimate: where the drone was), `cell`, `steps`, `path_m`, `rss_dbm`,
    `final`, `reason`, `sim_time_s`."""
    tx_ids: list[str] = field(default_factory=list)
    """Transmitter ids heard with a signal, in the order first heard (none without ids)."""
    rss_dbm: float | None = None
    threshold_dbm: float = math.nan
    search_wall_s: float = 0.0
    search_sim_s: float | None = None
    flight_wall_s: float = 0.0
    latencies_ms: list[float] = field(default_factory=list)
    decide_ms: list[float] = field(default_factory=list)
    """Wall milliseconds of every decision (reading in -> decision out), in order."""
    failsafes: list[str] = field(default_factory=list)
    events_undelivered: int = 0
    rss_dropped: int = 0
    """RSS samples refused during the flight (malformed, out of range, future, out of order)."""
    rss_dropped_reasons: dict[str, int] = field(default_factory=dict)
    """`rss_dropped` by reason (`sar_common.drops.DROP_REASONS`)."""
    commands_dropped: int = 0
    """Operator messages on the cmd topic that were not a command, dropped."""
    commands_ignored: dict[str, int] = field(default_factory=dict)
    """Commands not given during this flight, ignored, by reason (`retained`,
    `older_than_flight`)."""
    telemetry_refused: dict[str, int] = field(default_factory=dict)
    """The vehicle's telemetry refused where it entered, by reason (`TelemetryGate`:
    heartbeat_unknown_autopilot, position_not_finite, position_out_of_range, position_jump,
    attitude_not_finite; and vehicle_from_another_sender: a UDP datagram claiming to be the
    vehicle, 1/1, from another address while the vehicle's own is still heard)."""
    vehicle_secured: bool | None = None
    """The autopilot's heartbeat showed the vehicle disarmed at the end (landed first if it
    was in the air); False: it could not be; None: no autopilot was ever heard."""
    secure_attempts: int = 0
    """Land and disarm commands sent after the flight had ended with the vehicle armed."""
    flight_log: str | None = None
    flight_mcap: str | None = None
    """`flight.mcap` beside the flight log: the same flight for Foxglove."""
    tlog: str | None = None
    plot: str | None = None
    battery: dict[str, Any] | None = None
    """The low-battery return: `returned_low_battery`, `level_at_return_pct`, `home_path_m`,
    `reserve_pct`, `landed_pct`, `home_xy` (the cell centres the way home went through), and
    the last reading (`last`: pct, voltage_v, current_a)."""

    @property
    def exit_code(self) -> int:
        return 0 if self.outcome == "found" else 1

    def summary(self) -> dict[str, Any]:
        lat = np.array(self.latencies_ms) if self.latencies_ms else None
        out = asdict(self)
        out.pop("latencies_ms")
        out.pop("decide_ms")
        out["cells"] = [list(c) for c in self.cells]
        out["path_xy"] = [[round(x, 3), round(y, 3)] for x, y in self.path_xy]
        if lat is not None:
            out["latency_ms"] = {"median": float(np.median(lat)),
                                 "p99": float(np.percentile(lat, 99)), "n": int(lat.size)}
        if self.decide_ms:
            dec = np.array(self.decide_ms)
            out["decide_ms"] = {"median": float(np.median(dec)),
                                "p99": float(np.percentile(dec, 99)),
                                "max": float(dec.max()), "n": int(dec.size)}
        return out


class SearchEnded(Exception):
    """The search ended inside a failsafe; carries the flight's result."""

    def __init__(self, result: FlightResult) -> None:
        self.result = result
        super().__init__(result.reason)


@dataclass
class Tally:
    """What the flight has done so far: steps, cells, readings, latencies and failsafes.

    Times: `search_t0` on the monotonic clock (wall seconds); reading times `*_rss_t` on the
    receiver's clock (the simulated time of the autopilot, for the simulated receiver).
    """

    threshold_dbm: float
    progress: SearchProgress = field(default_factory=SearchProgress)
    cells: list[tuple[int, int]] = field(default_factory=list)
    path_xy: list[tuple[float, float]] = field(default_factory=list)
    latencies_ms: list[float] = field(default_factory=list)
    decide_ms: list[float] = field(default_factory=list)
    failsafes: list[str] = field(default_factory=list)
    declarations: list[dict[str, Any]] = field(default_factory=list)
    tx_ids: list[str] = field(default_factory=list)
    searcher: str | None = None
    last_rss_dbm: float | None = None
    last_rss_t: float | None = None
    first_rss_t: float | None = None
    search_t0: float | None = None

    def at(self, xy: tuple[float, float]) -> None:
        """The search is at this cell centre (plan metres): extends `path_xy` if it moved."""
        if not self.path_xy or self.path_xy[-1] != xy:
            self.path_xy.append(xy)

    def reading(self, rss_dbm: float | None, t: float) -> None:
        """The reading a decision is made on: its level (dBm, None for no signal)
        and its time stamp."""
        self.last_rss_dbm, self.last_rss_t = rss_dbm, t
        if self.first_rss_t is None:
            self.first_rss_t = t

    def search_wall_s(self) -> float:
        """Wall seconds since the search began (0 before)."""
        return 0.0 if self.search_t0 is None else time.monotonic() - self.search_t0

    def search_sim_s(self) -> float | None:
        """Receiver-clock seconds from the first reading to the last."""
        if self.first_rss_t is None or self.last_rss_t is None:
            return None
        return self.last_rss_t - self.first_rss_t

    def result(self, outcome: Outcome, reason: str,
               estimate: tuple[float, float] | None = None,
               rss: float | None = None) -> FlightResult:
        p = self.progress
        return FlightResult(
            outcome=outcome, reason=reason, steps=p.steps, path_m=p.path_m,
            wall_blocks=p.wall_blocks, cells=list(self.cells), path_xy=list(self.path_xy),
            searcher=self.searcher, estimate_xy=estimate, rss_dbm=rss,
            declarations=[dict(d) for d in self.declarations], tx_ids=list(self.tx_ids),
            threshold_dbm=self.threshold_dbm, search_wall_s=self.search_wall_s(),
            search_sim_s=self.search_sim_s(), latencies_ms=list(self.latencies_ms),
            decide_ms=list(self.decide_ms), failsafes=list(self.failsafes))
