"""The tunables of one flight (`FlightOptions`): altitude, limits, tolerances and failsafe times."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["FlightOptions"]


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
    """Horizontal distance to the setpoint that counts as arrived at once."""
    settled_tol_m: float = 0.25
    """... and once the vehicle has stopped making progress toward it (a real position
    controller settles a few centimetres off: ArduCopter 5.8 cm); farther: a wall block."""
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
    rss_future_s: float = 0.5
    """A sample stamped more than this after the autopilot's clock now (autopilot seconds) is
    refused as from the future (when the receiver shares that clock)."""
    link_timeout_s: float = 3.0
    """No autopilot heartbeat this long: the link is lost (MAVSDK's own limit is 3 s)."""
    link_resume_s: float = 30.0
    """The link back within this long: resume the search; later: land when it is back."""
    land_timeout_s: float = 60.0
    """Wait this long for a landing or a return to finish."""
    secure_timeout_s: float = 90.0
    """A flight that ended with the vehicle armed: land and disarm it within this long."""
    secure_attempts: int = 4
    """... in at most this many commands (land or disarm), each retried by the backend."""
    disarm_wait_s: float = 1.0
    """After a landing: wait this long for the autopilot's own disarm before commanding one."""
    mqtt_flush_s: float = 5.0
    """At the end, wait this long for queued events to reach the broker."""
    speed_mps: float = 1.0
    """The mission's `uav.speed_mps`: how fast the way home is flown (low-battery return)."""
    battery_reserve_pct: float = 20.0
    """Charge (%) the vehicle must still have when it has flown home and landed: the search
    returns once what is left above it only just covers the way home (battery_return.py).
    0 or less: no low-battery return."""
