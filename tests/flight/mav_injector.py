"""An attacker on the MAVLink link, run as a process of its own by the signing tests.

It sends, to every `--to HOST:PORT`, arm, forced disarm, land, mode change and far-away
setpoint packets, in three forms, and writes how many of each form it sent as JSON:
- `unsigned`: plain MAVLink 2, as the companion (1/191) and as a ground station (255/190);
- `bad_signature`: the same, signed with a key of its own;
- `replay`: frames the companion really sent, taken from its `--capture` tlog once they are at
  least a second old (so the vehicle has certainly seen them), plus packets signed with the real
  key but with old timestamps (what a capture from an earlier flight looks like): an older
  timestamp on the companion's stream, and a new stream two minutes in the past. The real key
  is read only for those (`--key`); an attacker cannot make any frame the vehicle accepts.

To `--spoof HOST:PORT` (the companion's own port) it sends unsigned autopilot telemetry
(HEARTBEAT disarmed in LAND, LOCAL_POSITION_NED far away), as the vehicle (1/1).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import struct
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

from sar_common.mav.signing import NEW_STREAM_WINDOW, SigningKey, timestamp_now

ARM, LAND, DO_SET_MODE = 400, 21, 176
FORCE = 21196


def encoder(src: tuple[int, int], key: bytes | None = None, *, ts: int = 0,
            link_id: int = 0) -> mav2.MAVLink:
    mav = mav2.MAVLink(None, *src)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = ts or timestamp_now()
    return mav


def attack(mav: mav2.MAVLink) -> list[bytes]:
    """Arm, forced disarm, land, LAND mode (ArduCopter 9 / PX4 AUTO_LAND) and a setpoint 30 m
    away: every one would end or hijack the search if obeyed."""
    msgs: list[Any] = [
        mav2.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0),
        mav2.MAVLink_command_long_message(1, 1, ARM, 0, 0, FORCE, 0, 0, 0, 0, 0),
        mav2.MAVLink_command_long_message(1, 1, LAND, 0, 0, 0, 0, 0, 0, 0, 0),
        mav2.MAVLink_command_long_message(1, 1, DO_SET_MODE, 0, 1, 9, 0, 0, 0, 0, 0),
        mav2.MAVLink_command_long_message(1, 1, DO_SET_MODE, 0, 1, 4, 6, 0, 0, 0, 0),
        mav2.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 3576, 30.0, 30.0, -1.5, 0, 0, 0, 0, 0, 0, 0, 0),
    ]
    return [bytes(m.pack(mav)) for m in msgs]


def captured(tlog: Path, src: tuple[int, int]) -> list[bytes]:
    """Signed frames from `src` in a tlog, at least a second older than its newest entry."""
    data = tlog.read_bytes()
    parser = mav2.MAVLink(None)
    parser.robust_parsing = True
    entries: list[tuple[int, bytes]] = []
    i = 0
    while i + 8 < len(data):
        (t_us,) = struct.unpack(">Q", data[i:i + 8])
        i += 8
        if data[i] != 0xFD or i + 10 > len(data):
            break
        length = 10 + data[i + 1] + 2 + (13 if data[i + 2] & 1 else 0)
        frame = data[i:i + length]
        i += length
        if len(frame) == length and (frame[5], frame[6]) == src and frame[2] & 1:
            entries.append((t_us, frame))
    if not entries:
        return []
    newest = max(t for t, _ in entries)
    return [f for t, f in entries if t <= newest - 1_000_000]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--to", action="append", default=[], help="autopilot HOST:PORT")
    ap.add_argument("--spoof", action="append", default=[], help="companion HOST:PORT")
    ap.add_argument("--key", type=Path, required=True)
    ap.add_argument("--capture", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    real = SigningKey.load(args.key).secret
    mine = os.urandom(32)
    now = timestamp_now()
    sent = {"unsigned": 0, "bad_signature": 0, "replay": 0, "spoofed": 0}
    replays = captured(args.capture, (1, 191))
    if not replays:
        raise SystemExit(f"nothing to replay in {args.capture}")
    # Keep every 10th captured frame: heartbeats, commands and setpoints alike.
    replays = replays[::10] + [f for f in replays if f[7] == 76 and f[8] == 0]   # COMMAND_LONG
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for target in args.to:
            host, port = target.rsplit(":", 1)
            dest = (host, int(port))
            forms = {
                "unsigned": attack(encoder((1, 191))) + attack(encoder((255, 190))),
                "bad_signature": attack(encoder((1, 191), mine)) + attack(
                    encoder((255, 190), mine, link_id=3)),
                "replay": replays + attack(encoder((1, 191), real, ts=now - 30 * 100_000))
                + attack(encoder((1, 191), real, ts=now - 2 * NEW_STREAM_WINDOW, link_id=9)),
            }
            for form, frames in forms.items():
                for frame in frames:
                    s.sendto(frame, dest)
                    sent[form] += 1
        for target in args.spoof:
            host, port = target.rsplit(":", 1)
            vehicle = encoder((1, 1))
            msgs: list[Any] = [
                mav2.MAVLink_heartbeat_message(2, 3, 81, 9, 3, 3),
                mav2.MAVLink_local_position_ned_message(0, 40.0, -20.0, 0.0, 0, 0, 0),
                mav2.MAVLink_attitude_message(0, 0, 0, math.pi, 0, 0, 0),
            ]
            for m in msgs:
                s.sendto(bytes(m.pack(vehicle)), (host, int(port)))
                sent["spoofed"] += 1
    args.out.write_text(json.dumps(sent))


if __name__ == "__main__":
    main()
