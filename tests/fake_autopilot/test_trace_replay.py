"""Replay the companion's requests recorded against a real ArduCopter SITL (traces/*.tlog)
against the ardupilot personality, and compare the answers with the recorded ones.

The requests (every frame from compid 191, bytes as recorded) are sent when the fake
autopilot's simulated boot time reaches the recorded boot time; a second link (a GCS, sysid
255) streams ATTITUDE to read that time. The autopilot runs with `--slow-ekf`, the documented
option that reproduces the recorded start-up (position estimate at 41.6 s). Compared: COMMAND_ACK
results in order, PARAM_VALUE replies (and silences), MESSAGE_INTERVAL before its ACK, the
heartbeat states per phase, the extra heartbeat on every mode change, when HOME_POSITION and
LOCAL_POSITION_NED start, and the set of message types. Deliberate differences, each a
documented option or limitation (fake_autopilot/README.md): no TIMESYNC; a short parameter
table (param_count differs); no unsolicited PARAM_VALUE (BARO*, INS*, STAT_*).
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fa_support import MISSION1
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2
from testkit import free_port

TRACES = Path("/work/shared/traces")
RECORDINGS = sorted(TRACES.glob("*.tlog")) if TRACES.exists() else []
SPEED = 6.0
pytestmark = [pytest.mark.timeout(120),
              pytest.mark.skipif(not RECORDINGS, reason="no recorded traces")]


@dataclass
class Event:
    t_boot: float          # autopilot boot time (s) when it happened
    wall: float            # our wall clock (replay only)
    src: str               # "CC" request or "AP" answer
    msg: Any


@dataclass
class Recording:
    requests: list[Event] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    end_boot_s: float = 0.0


def load(path: Path) -> Recording:
    """Recorded frames with their autopilot boot times (from AP time_boot_ms)."""
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    raw: list[tuple[float, Any]] = []
    offset = None
    while (m := conn.recv_match()) is not None:
        if m.get_type() == "BAD_DATA":
            continue
        raw.append((m._timestamp, m))
        if offset is None and m.get_srcComponent() == 1 and hasattr(m, "time_boot_ms"):
            offset = m._timestamp - m.time_boot_ms / 1000.0
    assert offset is not None
    rec = Recording()
    for ts, m in raw:
        ev = Event(ts - offset, 0.0, "CC" if m.get_srcComponent() == 191 else "AP", m)
        rec.events.append(ev)
        if ev.src == "CC":
            rec.requests.append(ev)
    rec.end_boot_s = rec.events[-1].t_boot + 1.0
    return rec


def replay(rec: Recording, port_a: int, port_b: int) -> list[Event]:
    """Send the recorded requests on link A at their boot times; collect link A's answers."""
    sa = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sa.bind(("127.0.0.1", port_a))
    sb = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sb.bind(("127.0.0.1", port_b))
    pa, pb = mav2.MAVLink(None), mav2.MAVLink(None, 255, 190)
    pa.robust_parsing = pb.robust_parsing = True
    out: list[Event] = []
    sim_now = -1.0
    addr_a = addr_b = None
    asked = False
    i = 0
    deadline = time.monotonic() + rec.end_boot_s / SPEED + 20
    try:
        while time.monotonic() < deadline:
            if addr_b is not None and not asked:
                req = mav2.MAVLink_command_long_message(1, 1, 511, 0, 30, 20000, 0, 0, 0, 0, 0)
                sb.sendto(req.pack(pb), addr_b)
                asked = True
            while i < len(rec.requests) and addr_a is not None and (
                    rec.requests[i].t_boot <= sim_now):
                sa.sendto(rec.requests[i].msg.get_msgbuf(), addr_a)
                out.append(Event(sim_now, time.monotonic(), "CC", rec.requests[i].msg))
                i += 1
            if i >= len(rec.requests) and sim_now > rec.end_boot_s:
                break
            ready, _, _ = select.select([sa, sb], [], [], 0.05)
            for s in ready:
                data, addr = s.recvfrom(65535)
                if s is sb:
                    addr_b = addr
                    for m in pb.parse_buffer(data) or []:
                        if m.get_type() == "ATTITUDE":
                            sim_now = m.time_boot_ms / 1000.0
                else:
                    addr_a = addr
                    now = time.monotonic()
                    for m in pa.parse_buffer(data) or []:
                        if hasattr(m, "time_boot_ms"):
                            sim_now = max(sim_now, m.time_boot_ms / 1000.0)
                        out.append(Event(sim_now, now, "AP", m))
    finally:
        sa.close()
        sb.close()
    assert i == len(rec.requests), f"replayed only {i} of {len(rec.requests)} requests"
    return out


# ---- what is compared -------------------------------------------------------------------
def acks(events: list[Event]) -> list[tuple[int, int]]:
    return [(e.msg.command, e.msg.result) for e in events
            if e.src == "AP" and e.msg.get_type() == "COMMAND_ACK"]


def param_answers(events: list[Event]) -> list[tuple[str, Any]]:
    """For each PARAM_REQUEST_READ: the PARAM_VALUE answering it, or None."""
    out: list[tuple[str, Any]] = []
    for k, e in enumerate(events):
        if e.src != "CC" or e.msg.get_type() != "PARAM_REQUEST_READ":
            continue
        want = e.msg.param_id if e.msg.param_index < 0 else None
        found = None
        for f in events[k + 1:]:
            if f.t_boot > e.t_boot + 2.0:
                break
            if f.src == "AP" and f.msg.get_type() == "PARAM_VALUE" and (
                    f.msg.param_id == want if want else f.msg.param_index == e.msg.param_index):
                found = (f.msg.param_id, f.msg.param_value, f.msg.param_type,
                         f.msg.param_index)
                break
        out.append((want or f"#{e.msg.param_index}", found))
    return out


def heartbeat_states(events: list[Event]) -> list[tuple[float, tuple[int, int, int]]]:
    """(boot time, (base_mode, custom_mode, system_status)) at each change."""
    out: list[tuple[float, tuple[int, int, int]]] = []
    for e in events:
        m = e.msg
        if e.src == "AP" and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            st = (m.base_mode, m.custom_mode, m.system_status)
            assert (m.type, m.autopilot, m.mavlink_version) == (2, 3, 3)
            if not out or out[-1][1] != st:
                out.append((e.t_boot, st))
    return out


def long_states(states: list[tuple[float, tuple[int, int, int]]], end: float,
                min_s: float) -> list[tuple[int, int, int]]:
    """The states that lasted at least `min_s` (so a 1 Hz heartbeat cannot miss them)."""
    out = []
    for k, (t, st) in enumerate(states):
        t_next = states[k + 1][0] if k + 1 < len(states) else end
        if t_next - t >= min_s:
            out.append(st)
    return out


def is_subsequence(small: list[Any], big: list[Any]) -> bool:
    it = iter(big)
    return all(any(x == y for y in it) for x in small)


def first_time(events: list[Event], kind: str) -> float:
    return next((e.t_boot for e in events if e.src == "AP" and e.msg.get_type() == kind),
                math.inf)


def texts(events: list[Event]) -> set[str]:
    return {e.msg.text for e in events if e.src == "AP" and e.msg.get_type() == "STATUSTEXT"}


@pytest.mark.parametrize("path", RECORDINGS, ids=[p.stem for p in RECORDINGS])
def test_replay_matches_recording(path: Path, autopilot: Any) -> None:
    rec = load(path)
    port_a, port_b = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
    autopilot(MISSION1, "--personality", "ardupilot", "--slow-ekf", "--speed", str(SPEED),
              "--link", f"udpout://127.0.0.1:{port_a}", "--link",
              f"udpout://127.0.0.1:{port_b}", "--no-zenoh", "--home-lat", "-35.363261",
              "--home-lon", "149.165230", "--home-alt", "584.09")
    ours = replay(rec, port_a, port_b)

    # 1. one COMMAND_ACK per command, same results, same order; none for SET_MODE
    assert acks(ours) == acks(rec.events)
    assert not any(c == 11 for c, _ in acks(ours))

    # 2. parameter reads: the same answers, and silence for unknown names
    for (name, want), (_, got) in zip(param_answers(rec.events), param_answers(ours),
                                      strict=True):
        if want is None:
            assert got is None, name
        else:
            assert got is not None, name
            assert (got[0], got[2], got[3]) == (want[0], want[2], want[3])
            assert got[1] == pytest.approx(want[1])

    # 3. heartbeat states: ours are all recorded ones; the lasting recorded ones, in order
    rec_states = heartbeat_states(rec.events)
    our_states = heartbeat_states(ours)
    # a state may be too short-lived for one recording's 1 Hz heartbeat: use both recordings
    seen_states = {s for r in RECORDINGS for _, s in heartbeat_states(load(r).events)}
    assert {s for _, s in our_states} <= seen_states
    assert is_subsequence(long_states(rec_states, rec.end_boot_s, 2.0),
                          [s for _, s in our_states])

    # 4. an extra heartbeat at once on each mode change (DO_SET_MODE and SET_MODE)
    current = None
    for k, e in enumerate(ours):
        m = e.msg
        if e.src == "AP" and m.get_type() == "HEARTBEAT":
            current = m.custom_mode
        new_mode = None
        if e.src == "CC" and m.get_type() == "SET_MODE":
            new_mode = m.custom_mode
        elif e.src == "CC" and m.get_type() == "COMMAND_LONG" and m.command == 176:
            new_mode = int(m.param2)
        if new_mode is None or new_mode not in (0, 4, 17, 9) or new_mode == current:
            continue
        hb = next((f for f in ours[k + 1:] if f.src == "AP" and f.msg.get_type() == "HEARTBEAT"
                   and f.msg.custom_mode == new_mode), None)
        assert hb is not None and hb.wall - e.wall < 0.1 / SPEED + 0.05

    # 5. GET_MESSAGE_INTERVAL: MESSAGE_INTERVAL before the ACK, same value
    for evs in (rec.events, ours):
        kinds = [(e.msg.get_type(), getattr(e.msg, "command", None)) for e in evs
                 if e.src == "AP" and e.msg.get_type() in ("MESSAGE_INTERVAL", "COMMAND_ACK")]
        if ("MESSAGE_INTERVAL", None) in kinds:
            k = kinds.index(("MESSAGE_INTERVAL", None))
            assert kinds[k + 1] == ("COMMAND_ACK", 510)
    rec_mi = [(e.msg.message_id, e.msg.interval_us) for e in rec.events
              if e.msg.get_type() == "MESSAGE_INTERVAL"]
    our_mi = [(e.msg.message_id, e.msg.interval_us) for e in ours
              if e.msg.get_type() == "MESSAGE_INTERVAL"]
    assert our_mi == rec_mi

    # 6. when home and the local position start (only once they exist, not when asked)
    for kind in ("HOME_POSITION", "LOCAL_POSITION_NED"):
        t_rec, t_our = first_time(rec.events, kind), first_time(ours, kind)
        assert math.isinf(t_rec) == math.isinf(t_our), kind
        if not math.isinf(t_rec):
            assert abs(t_our - t_rec) < 1.5, (kind, t_rec, t_our)

    # 7. message types: the same, but for the documented differences
    rec_types = {e.msg.get_type() for e in rec.events if e.src == "AP"}
    our_types = {e.msg.get_type() for e in ours if e.src == "AP"}
    assert rec_types - our_types <= {"TIMESYNC"}
    assert our_types - rec_types <= set()

    # 8. the STATUSTEXTs the client reacts to
    wanted = {"No such mode 99", "Arm: Need Position Estimate", "Arming motors",
              "Disarming motors", "Arm: System not initialised",
              "ArduCopter V4.7.0-dev (f6e2bfd1)", "Frame: QUAD/PLUS"}
    assert texts(ours) & wanted == texts(rec.events) & wanted
