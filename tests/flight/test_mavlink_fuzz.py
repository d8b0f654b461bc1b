"""Garbage into the companion's own MAVLink port while it flies: it flies on and finds the victim.

A seeded fuzzer sends up to `PACKETS` datagrams to the port the companion listens on, as fast as
it can, for the whole flight: random bytes; real frames (as the vehicle, 1/1) with one byte
changed or cut short; MAVLink 2 headers with any length and message id; and well-formed frames
from other senders (a ground station, another companion). None of them is a valid frame from
the vehicle, so none may change what the flight does.
"""

from __future__ import annotations

import os
import random
import socket
import threading
from pathlib import Path

import pytest
from flight_support import FP2, FlightStack
from pymavlink.dialects.v20 import ardupilotmega as mav2

HERE = Path(__file__).resolve().parent
PACKETS = 100_000


def vehicle_frames(rng: random.Random) -> list[bytes]:
    """Valid frames as the vehicle would send them (to be garbled before they are sent)."""
    mav = mav2.MAVLink(None, 1, 1)
    msgs = [mav2.MAVLink_heartbeat_message(2, rng.choice([3, 12, 99]), 81, 9, 3, 3),
            mav2.MAVLink_local_position_ned_message(5, rng.uniform(-1e4, 1e4), 1.0, -1.5,
                                                    0, 0, 0),
            mav2.MAVLink_command_ack_message(400, 0),
            mav2.MAVLink_extended_sys_state_message(0, 1)]
    return [bytes(m.pack(mav)) for m in msgs]


def others(rng: random.Random) -> list[bytes]:
    """Well-formed frames of other senders: a ground station, another companion."""
    gcs, peer = mav2.MAVLink(None, 255, 190), mav2.MAVLink(None, 1, 100)
    return [bytes(mav2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(gcs)),
            bytes(mav2.MAVLink_command_long_message(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)
                  .pack(gcs)),
            bytes(mav2.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(peer))]


def garbage(rng: random.Random) -> bytes:
    kind = rng.random()
    if kind < 0.35:
        return rng.randbytes(rng.randint(1, 280))
    if kind < 0.6:   # a real frame with one byte changed (its CRC no longer matches)
        frame = bytearray(rng.choice(vehicle_frames(rng)))
        i = rng.randrange(len(frame))
        frame[i] ^= rng.randint(1, 255)
        return bytes(frame)
    if kind < 0.8:   # a real frame cut short
        frame = rng.choice(vehicle_frames(rng))
        return frame[:rng.randrange(1, len(frame))]
    if kind < 0.92:  # a MAVLink 2 header with anything after it
        return bytes([0xFD, rng.randint(0, 255), rng.randint(0, 1), 0, rng.randint(0, 255),
                      1, 1, *rng.randbytes(3)]) + rng.randbytes(rng.randint(0, 260))
    return rng.choice(others(rng))


class Fuzzer(threading.Thread):
    def __init__(self, port: int, seed: int, limit: int) -> None:
        super().__init__(daemon=True)
        self.port, self.rng, self.limit = port, random.Random(seed), limit
        self.sent = 0
        self.stop = threading.Event()

    def run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            while self.sent < self.limit and not self.stop.is_set():
                try:
                    s.sendto(garbage(self.rng), ("127.0.0.1", self.port))
                except OSError:
                    continue
                self.sent += 1


@pytest.mark.parametrize(("backend", "personality"), [
    ("pymavlink", "ardupilot"), pytest.param("mavsdk", "px4", marks=pytest.mark.matrix)])
def test_garbage_on_the_companion_port_leaves_it_flying(tmp_path: Path, backend: str,
                                                        personality: str) -> None:
    env = {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "ORACLE_VICTIM": "38,27"}
    with FlightStack(tmp_path, mission=FP2, policy=None, personality=personality,
                     backend=backend, speed=20, fly_env=env,
                     fly_args=("--searcher", "oracle_searcher:make")) as stack:
        stack.wait_steps(1)
        fuzzer = Fuzzer(stack.mav, seed=17, limit=PACKETS)
        fuzzer.start()
        try:
            code, summary = stack.result(240)
        finally:
            fuzzer.stop.set()
            fuzzer.join(10)
        assert stack.fly is not None
        assert code == 0, stack.fly.text()[-3000:]
    assert summary["outcome"] == "found" and summary["vehicle_secured"] is True
    assert fuzzer.sent >= 10_000, fuzzer.sent   # it did fly through a flood
    assert summary["failsafes"] == [] and summary["wall_blocks"] == 0
