"""Support of the real-SITL tests: where the ArduCopter SITL binary is, a small two-room plan,
a pymavlink client on a TCP link, and the MAVLink conversation the differential test holds with
the real SITL and with `fake-autopilot --personality ardupilot`.

The binary is `$SAR_ARDUPILOT_SITL`, else `../shared/sitl/arducopter` next to the repository
(where CI has it); without one the tests are skipped. Waiting is on messages under monotonic
deadlines.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from pymavlink import mavutil
from testkit import REPO

from sar_common.mav.ids import MASK_POSITION, MASK_POSITION_YAW
from sar_common.mav.modes import CopterMode

__all__ = ["ALTITUDE_M", "PLAN", "START", "Client", "converse", "sitl_binary",
           "write_plan"]

START = (3.0, 5.0)
ALTITUDE_M = 1.5
PLAN: dict[str, Any] = {
    "name": "sitl-two-rooms",
    "floorplan": {"size_m": [12, 10],
                  "walls": [{"from": [6, 0], "to": [6, 10], "thickness_m": 0.2,
                             "material": "concrete"}],
                  "openings": [{"kind": "door", "center": [6, 5], "width_m": 1.2}]},
    "victim": {"antenna": {"pattern": "omni"}},
    "uav": {"start": list(START), "altitude_m": ALTITUDE_M,
            "receiver": {"antenna": {"pattern": "omni"}}},
    "search": {"max_steps": 40},
    "radio": {"reflections": 1},
}
"""12 m x 10 m, two rooms joined by a door at (6, 5); the victim unknown (given to rf-world
serve only); the SITL boots at the start (3, 5)."""


def sitl_binary() -> Path | None:
    """The ArduCopter SITL to fly, or None when none is installed."""
    given = os.environ.get("SAR_ARDUPILOT_SITL")
    path = Path(given) if given else REPO.parent / "shared" / "sitl" / "arducopter"
    return path if path.is_file() and os.access(path, os.X_OK) else None


def write_plan(tmp: Path) -> Path:
    out = tmp / "sitl-two-rooms.yaml"
    out.write_text(yaml.safe_dump(PLAN, sort_keys=False))
    return out


class Client:
    """pymavlink as the companion (1/191) on `tcp:127.0.0.1:PORT`, 1 Hz heartbeat."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=1,
                                               source_component=191, autoreconnect=False)
        self.seen: list[Any] = []
        self._last_hb = 0.0

    @property
    def mav(self) -> Any:
        return self.conn.mav

    def close(self) -> None:
        self.conn.close()

    def recv(self) -> Any:
        if time.monotonic() - self._last_hb > 1.0:
            self.mav.heartbeat_send(18, 8, 0, 0, 4)
            self._last_hb = time.monotonic()
        m = self.conn.recv_match(blocking=True, timeout=0.05)
        if m is not None and m.get_type() != "BAD_DATA":
            self.seen.append(m)
        return m

    def wait(self, kind: str, cond: Callable[[Any], bool] = lambda m: True,
             timeout: float = 5.0) -> Any:
        """The next message of `kind` from the autopilot (1/1) for which `cond` holds;
        TimeoutError."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.recv()
            if m is not None and m.get_type() == kind and m.get_srcComponent() == 1 and cond(m):
                return m
        raise TimeoutError(f"no {kind} satisfying the condition within {timeout} s")

    def command(self, command: int, *params: float, timeout: float = 3.0) -> int:
        """COMMAND_LONG; the result of its COMMAND_ACK."""
        p = [*params, *([0.0] * (7 - len(params)))]
        self.mav.command_long_send(1, 1, command, 0, *p)
        return int(self.wait("COMMAND_ACK", lambda m: m.command == command, timeout).result)

    def command_until(self, command: int, *params: float, ok: int = 0,
                      timeout: float = 60.0) -> int:
        """The command repeated while refused (pre-arm checks still failing), up to
        `timeout`; the last result."""
        deadline = time.monotonic() + timeout
        while True:
            result = self.command(command, *params)
            if result == ok or time.monotonic() > deadline:
                return result
            self.wait("HEARTBEAT", timeout=3.0)

    def target(self, north: float, east: float, down: float, yaw: float | None = None) -> None:
        mask = MASK_POSITION if yaw is None else MASK_POSITION_YAW
        self.mav.set_position_target_local_ned_send(0, 1, 1, 1, mask, north, east, down,
                                                    0, 0, 0, 0, 0, 0, yaw or 0.0, 0)


def _heading_deg(yaw: float) -> int:
    """Yaw (rad) as a heading in degrees, to the nearest of the eight moves (45 degrees)."""
    return int(round(math.degrees(yaw) % 360.0 / 45.0) * 45) % 360


def converse(c: Client, *, move_s: float = 30.0) -> dict[str, Any]:
    """The conversation: telemetry requests, bad commands, GUIDED, arming, take-off, a position
    target, yaw by setpoint and by command, land. Returns each answer by a name.

    Answers are what a companion acts on: ACK results, the heartbeat's mode, base_mode and
    system_status, the landed state, and whether the vehicle got where it was sent (within
    tolerances that say "arrived", not how it flew). A message that never comes is the answer
    None (the conversation goes on, so that every difference is seen)."""
    def first(kind: str, cond: Callable[[Any], bool] = lambda m: True,
              timeout: float = 5.0) -> Any:
        try:
            return c.wait(kind, cond, timeout)
        except TimeoutError:
            return None

    def hb_of(m: Any) -> tuple[int, int, int] | None:
        return None if m is None else (m.custom_mode, m.base_mode, m.system_status)

    a: dict[str, Any] = {}
    hb = c.wait("HEARTBEAT", timeout=10.0)
    a["heartbeat at connect"] = (hb.type, hb.autopilot, hb.custom_mode, hb.base_mode,
                                 hb.system_status)
    for mid, hz in (("LOCAL_POSITION_NED", 10), ("EXTENDED_SYS_STATE", 2), ("ATTITUDE", 10),
                    ("POSITION_TARGET_LOCAL_NED", 4)):
        msg_id = getattr(mavutil.mavlink, f"MAVLINK_MSG_ID_{mid}")
        a[f"SET_MESSAGE_INTERVAL {mid}"] = c.command(511, msg_id, 1e6 / hz)
    a["LOCAL_POSITION_NED streams"] = first("LOCAL_POSITION_NED") is not None
    a["GET_MESSAGE_INTERVAL LOCAL_POSITION_NED"] = c.command(510, 32)
    interval = next((m for m in reversed(c.seen) if m.get_type() == "MESSAGE_INTERVAL"), None)
    a["MESSAGE_INTERVAL (id, us)"] = None if interval is None else (interval.message_id,
                                                                    interval.interval_us)
    a["REQUEST_MESSAGE AUTOPILOT_VERSION"] = c.command(512, 148)
    av = next((m for m in c.seen if m.get_type() == "AUTOPILOT_VERSION"), None) or \
        first("AUTOPILOT_VERSION", timeout=2.0)
    a["AUTOPILOT_VERSION (major, minor, MAVLink 2, COMMAND_INT, LOCAL_NED targets)"] = (
        None if av is None else (av.flight_sw_version >> 24, av.flight_sw_version >> 16 & 0xFF,
                                 bool(av.capabilities & 0x2000), bool(av.capabilities & 0x8),
                                 bool(av.capabilities & 0x80)))
    a["REQUEST_MESSAGE HOME_POSITION (home set)"] = c.command(512, 242)
    a["HOME_POSITION arrives"] = first("HOME_POSITION", timeout=3.0) is not None
    c.mav.param_request_read_send(1, 1, b"DISARM_DELAY", -1)
    p = first("PARAM_VALUE", lambda m: m.param_id == "DISARM_DELAY")
    a["PARAM DISARM_DELAY"] = None if p is None else p.param_value
    es = first("EXTENDED_SYS_STATE")
    a["landed state on the ground"] = None if es is None else es.landed_state
    a["unknown command 31000"] = c.command(31000)
    a["DO_SET_MODE 99 (no such mode)"] = c.command(176, 1, 99)
    a["DO_SET_MODE GUIDED"] = c.command(176, 1, CopterMode.GUIDED)
    a["heartbeat in GUIDED, disarmed"] = hb_of(
        first("HEARTBEAT", lambda m: m.custom_mode == CopterMode.GUIDED))
    a["NAV_TAKEOFF disarmed"] = c.command(22, 0, 0, 0, 0, 0, 0, ALTITUDE_M)
    a["ARM"] = c.command_until(400, 1)
    a["heartbeat armed on the ground"] = hb_of(first("HEARTBEAT", lambda m: m.base_mode & 128))
    a["NAV_TAKEOFF armed"] = c.command(22, 0, 0, 0, 0, 0, 0, ALTITUDE_M)
    a["in air after take-off"] = first("EXTENDED_SYS_STATE", lambda m: m.landed_state == 2,
                                       timeout=15.0) is not None
    a["reaches take-off altitude"] = first(
        "LOCAL_POSITION_NED", lambda m: abs(m.z + ALTITUDE_M) < 0.2, timeout=20.0) is not None
    a["heartbeat flying"] = hb_of(first("HEARTBEAT", lambda m: m.system_status == 4))
    c.target(0.0, 2.0, -ALTITUDE_M)  # 2 m east, no yaw
    a["reaches a position target (one message, not streamed)"] = first(
        "LOCAL_POSITION_NED", lambda m: math.hypot(m.x, m.y - 2.0) < 0.3 and abs(m.vy) < 0.2,
        timeout=move_s) is not None
    tgt = first("POSITION_TARGET_LOCAL_NED")
    a["POSITION_TARGET_LOCAL_NED echo (type_mask, N, E, D)"] = None if tgt is None else (
        tgt.type_mask, round(tgt.x, 1), round(tgt.y, 1), round(tgt.z, 1))
    att = first("ATTITUDE")
    a["heading after a move east, no yaw given"] = None if att is None else \
        _heading_deg(att.yaw)
    c.target(0.0, 2.0, -ALTITUDE_M, yaw=math.pi)  # face south, same place
    a["yaw by setpoint to 180 deg"] = first(
        "ATTITUDE", lambda m: abs(abs(m.yaw) - math.pi) < 0.1, timeout=15.0) is not None
    a["CONDITION_YAW 270 deg"] = c.command(115, 270, 45, 0, 0)
    a["yaw by command to 270 deg"] = first(
        "ATTITUDE", lambda m: abs(m.yaw % (2 * math.pi) - 1.5 * math.pi) < 0.1,
        timeout=15.0) is not None
    a["NAV_LAND"] = c.command(21)
    a["heartbeat landing"] = hb_of(first("HEARTBEAT", lambda m: m.custom_mode == CopterMode.LAND))
    a["landed after landing"] = first("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1,
                                      timeout=30.0) is not None
    a["heartbeat after auto-disarm"] = hb_of(
        first("HEARTBEAT", lambda m: not m.base_mode & 128, timeout=15.0))
    pos = first("LOCAL_POSITION_NED")
    a["on the floor where it was sent"] = pos is not None and pos.z > -0.1 and \
        math.hypot(pos.x, pos.y - 2) < 0.5
    texts = [m.text for m in c.seen if m.get_type() == "STATUSTEXT"]
    a["STATUSTEXT 'No such mode 99'"] = "No such mode 99" in texts
    a["STATUSTEXT 'Disarming motors'"] = "Disarming motors" in texts
    return a
