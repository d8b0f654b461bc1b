"""Thousands of random and mutated packets, then the vehicle must still fly.

Garbage, bit-flipped and truncated frames, MAVLink 1, frames for other systems, valid-CRC
frames with random payloads and well-formed messages with absurd field values all go to a
second link of the autopilot; none may crash it, the bad ones are counted (FAKE_BAD_FRAMES),
and afterwards pymavlink flies it on the first link as usual. With MAVLink 2 signing on, the
same fuzz (none of it signed with the key) is refused and counted (FAKE_SIG_REFUSED) on top, and
the signed client flies it just the same.
"""

from __future__ import annotations

import json
import math
import random
import socket
import struct
import time
from pathlib import Path
from typing import Any

import pytest
from fa_support import MISSION1, Client
from pymavlink.dialects.v10 import ardupilotmega as mav1
from pymavlink.dialects.v20 import ardupilotmega as mav2
from pymavlink.generator.mavcrc import x25crc
from testkit import free_port

from sar_common.mav.signing import SigningKey, timestamp_now

pytestmark = pytest.mark.timeout(120)
N_PACKETS = 6000
WEIRD_FLOATS = [math.nan, math.inf, -math.inf, 1e30, -1e30, 0.0, -0.0, 1.0, 3.4e38, 1e-45]
COMMANDS = [16, 17, 20, 21, 22, 115, 176, 178, 179, 192, 246, 300, 400, 510, 511, 512, 520,
            31000, 0, 65535]


def rfloat(rng: random.Random) -> float:
    return rng.choice(WEIRD_FLOATS) if rng.random() < 0.4 else rng.uniform(-1e4, 1e4)


def valid_messages(rng: random.Random) -> list[Any]:
    """Well-formed messages with wild values (mostly for us, some for other systems)."""
    def tsys() -> int:
        return 1 if rng.random() < 0.8 else rng.randrange(0, 256)
    return [
        mav2.MAVLink_command_long_message(tsys(), rng.choice([0, 1, 100]), rng.choice(COMMANDS),
                                          rng.randrange(256), *[rfloat(rng) for _ in range(7)]),
        mav2.MAVLink_command_int_message(tsys(), 1, rng.randrange(20), rng.choice(COMMANDS),
                                          0, 0, *[rfloat(rng) for _ in range(4)],
                                          rng.randrange(-2**31, 2**31),
                                          rng.randrange(-2**31, 2**31), rfloat(rng)),
        mav2.MAVLink_set_position_target_local_ned_message(
            0, tsys(), 1, rng.randrange(0, 25), rng.randrange(0, 65536),
            *[rfloat(rng) for _ in range(11)]),
        mav2.MAVLink_param_set_message(tsys(), 1, bytes(rng.randrange(32, 127) for _ in range(
            rng.randrange(0, 17))), rfloat(rng), rng.randrange(0, 12)),
        mav2.MAVLink_param_request_read_message(tsys(), 1, b"NO_SUCH",
                                                rng.randrange(-32768, 32768)),
        mav2.MAVLink_set_mode_message(tsys(), rng.randrange(256), rng.randrange(2**32)),
        mav2.MAVLink_request_data_stream_message(tsys(), 1, rng.randrange(256),
                                                 rng.randrange(65536), rng.randrange(2)),
        mav2.MAVLink_set_gps_global_origin_message(tsys(), rng.randrange(-2**31, 2**31),
                                                   rng.randrange(-2**31, 2**31),
                                                   rng.randrange(-2**31, 2**31)),
        mav2.MAVLink_mission_count_message(tsys(), 1, rng.randrange(65536)),
        mav2.MAVLink_heartbeat_message(rng.randrange(256), rng.randrange(256),
                                       rng.randrange(256), rng.randrange(2**32),
                                       rng.randrange(256), 3),
    ]


def random_payload_frame(rng: random.Random, seq: int) -> bytes:
    """A frame with a correct CRC but a random payload, for a random known message id."""
    msg_id = rng.choice(list(mav2.mavlink_map))
    cls = mav2.mavlink_map[msg_id]
    plen = rng.randrange(1, 256)
    payload = bytes(rng.randrange(256) for _ in range(plen))
    header = struct.pack("<BBBBBBBHB", 0xFD, plen, 0, 0, seq & 0xFF, rng.randrange(256),
                         rng.randrange(256), msg_id & 0xFFFF, msg_id >> 16)
    crc = x25crc(header[1:] + payload)
    crc.accumulate(bytes([cls.crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def packets(rng: random.Random) -> list[bytes]:
    src = mav2.MAVLink(None, 1, 191)
    src1 = mav1.MAVLink(None, 1, 191)
    out: list[bytes] = []
    for i in range(N_PACKETS):
        kind = rng.randrange(7)
        if kind == 0:
            out.append(bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300))))
        elif kind in (1, 2):
            frame = bytearray(rng.choice(valid_messages(rng)).pack(src))
            for _ in range(rng.randrange(1, 6)):
                frame[rng.randrange(len(frame))] ^= 1 << rng.randrange(8)
            if kind == 2:
                frame = frame[:rng.randrange(1, len(frame))]
            out.append(bytes(frame))
        elif kind == 3:
            out.append(bytes(mav1.MAVLink_command_long_message(
                1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(src1)))
        elif kind == 4:
            out.append(random_payload_frame(rng, i))
        elif kind == 5:
            frames = [m.pack(src) for m in rng.sample(valid_messages(rng), 3)]
            out.append(b"".join(frames) + bytes(rng.randrange(256) for _ in range(5)))
        else:
            out.append(rng.choice(valid_messages(rng)).pack(src))
    return out


def drain(s: socket.socket, port: int, signer: Any, timeout: float = 10.0) -> None:
    """Wait until the autopilot has worked through the fuzz link: a marker command sent
    after the fuzz is answered on that link (datagrams of one socket are handled in order).
    `signer`: the pymavlink encoder of the marker (signed when signing is on)."""
    marker = mav2.MAVLink_command_long_message(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0)
    parser = mav2.MAVLink(None)
    parser.robust_parsing = True
    s.sendto(marker.pack(signer), ("127.0.0.1", port))
    s.settimeout(0.2)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            data = s.recv(65535)
        except TimeoutError:
            continue
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "COMMAND_ACK" and m.command == 31999:
                assert m.result == 3
                return
    raise AssertionError("the fuzz link was never drained")


def marker_signer(key: bytes | None) -> Any:
    mav = mav2.MAVLink(None, 1, 191)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 7
        mav.signing.timestamp = timestamp_now()
    return mav


@pytest.mark.parametrize(("personality", "signed"),
                         [("ardupilot", False), ("px4", False), ("ardupilot", True),
                          ("px4", True)])
def test_fuzz_then_fly(personality: str, signed: bool, autopilot: Any, tmp_path: Path) -> None:
    port = free_port(socket.SOCK_DGRAM)
    key = SigningKey.generate() if signed else None
    extra: list[str] = []
    if key is not None:
        extra = ["--signing-key", str(key.write(tmp_path / "mav.key"))]
    c = Client(port, signing=key.secret if key else None)
    signer = marker_signer(key.secret if key else None)
    ap = autopilot(MISSION1, "--personality", personality, "--speed", "5", "--no-zenoh",
                   "--link", f"udpout://127.0.0.1:{port}", "--link", "udpin://127.0.0.1:0",
                   "--companion-loss-action", "off", *extra)
    fuzz_port = ap.info["local_ports"][1]
    rng = random.Random(20261212)
    try:
        c.connect()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for k, pkt in enumerate(packets(rng)):
                s.sendto(pkt, ("127.0.0.1", fuzz_port))
                if k % 100 == 99:  # let it work through each batch (UDP buffers are finite)
                    drain(s, fuzz_port, signer)
                    while c.conn.recv_match(blocking=False) is not None:
                        pass   # keep reading the flight link, as a real client would
            drain(s, fuzz_port, signer)
        assert ap.proc.poll() is None
        assert c.command(512, 148).result == 0          # still answering
        assert c.param_value("FAKE_BAD_FRAMES", bytewise=personality == "px4") > 1000
        if signed:
            assert c.param_value("FAKE_SIG_REFUSED", bytewise=personality == "px4") > 1000
        # ... and still flies
        c.set_interval(32, 20)
        if personality == "ardupilot":
            assert c.command(176, 1, 4).result == 0, "GUIDED refused after fuzzing"
        else:
            assert c.command(176, 1, 4, 3).result == 0, "HOLD refused after fuzzing"
            assert c.command(400, 0, 21196).result == 0   # whatever the fuzz left:
            assert c.command(246, 1).result == 0          # a fresh boot
            c.wait("HEARTBEAT", lambda m: not m.base_mode & 128)
        assert c.command(400, 1, 21196).result == 0
        c.wait("HEARTBEAT", lambda m: m.base_mode & 128)
        alt = 1.5 if personality == "ardupilot" else math.nan
        takeoff = c.command(22, 0, 0, 0, 0, 0, 0, alt)
        assert takeoff.result == 0, [str(m) for m in c.seen[-60:]
                                     if m.get_type() in ("STATUSTEXT", "HEARTBEAT",
                                                         "LOCAL_POSITION_NED")]
        c.wait("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.5) < 0.05, timeout=20)
        if personality == "ardupilot":
            c.position_target(2.0, 1.0, -1.5)
        else:
            c.stream = lambda: c.position_target(2.0, 1.0, -1.5)
            for _ in range(40):
                if c.command(176, 1, 6).result == 0:
                    break
                c.wait("HEARTBEAT")
        c.wait("LOCAL_POSITION_NED", lambda m: math.hypot(m.x - 2, m.y - 1) < 0.1, timeout=30)
    finally:
        c.close()
        err = ap.stop()
    stats = json.loads(err.rsplit("stopped: ", 1)[1].splitlines()[0])
    bad = stats["bad_input"]
    for crash in ("decoder_crash", "handler_crash", "tick_crash", "encode_errors"):
        assert crash not in bad, (crash, err[err.find("Traceback") - 200:][:2500])
    assert "Traceback" not in err
    assert bad["mavlink1"] > 0 and bad["bad_crc"] > 0 and bad["truncated"] > 0
    if signed:
        assert stats["signing"]["refused"]["unsigned"] > 1000
