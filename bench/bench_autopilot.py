"""Benchmark of the fake autopilot over loopback UDP.

Prints:
  1. command round trip, COMMAND_LONG -> COMMAND_ACK: median and 99th percentile (ms);
  2. sustained telemetry rate: messages per second received, with the default PX4 streams
     and with every stream asked for at 250 Hz;
  3. the highest --speed at which the physics keeps its step rate (simulated time advances at
     >= 98 % of K x wall time, measured from time_boot_ms over a few seconds).

Usage: .venv/bin/python bench/bench_autopilot.py [--mission M] [--personality px4|ardupilot]
       [--commands N] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import selectors
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav2

REPO = Path(__file__).resolve().parents[1]
STREAM_IDS = (1, 24, 30, 31, 32, 33, 74, 147, 242, 245)
# floorplan1: from the start (25, 5) toward (10, 60), behind the lobby's north wall.
WALL_TARGET_NE = (55.0, -15.0)
PX4_HOME = (47.397742, 8.545594)


def start(mission: Path, personality: str, speed: float, *extra: str
          ) -> tuple[subprocess.Popen[str], int]:
    cmd = [sys.executable, "-m", "fake_autopilot.cli", str(mission), "--personality",
           personality, "--speed", str(speed), "--link", "udpin://127.0.0.1:0", "--tlog",
           "none", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            cwd=REPO, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        if sel.select(0.1):
            line = proc.stdout.readline()
            if line.startswith("fake-autopilot ready "):
                info = json.loads(line.split(" ", 2)[2])
                return proc, int(info["local_ports"][0])
    proc.kill()
    raise RuntimeError("fake-autopilot did not start")


def stop(proc: subprocess.Popen[str]) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class Peer:
    """A raw UDP MAVLink peer (sysid 1 compid 191)."""

    def __init__(self, port: int) -> None:
        self.addr = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.mav = mav2.MAVLink(None, 1, 191)
        self.parser = mav2.MAVLink(None)
        self.parser.robust_parsing = True

    def send(self, msg: mav2.MAVLink_message) -> None:
        self.sock.sendto(msg.pack(self.mav), self.addr)

    def recv(self, timeout: float) -> list[mav2.MAVLink_message]:
        self.sock.settimeout(timeout)
        try:
            data = self.sock.recv(65535)
        except TimeoutError:
            return []
        return self.parser.parse_buffer(data) or []

    def command(self, command: int, *params: float) -> mav2.MAVLink_message:
        p = list(params) + [0.0] * (7 - len(params))
        return mav2.MAVLink_command_long_message(1, 1, command, 0, *p)

    def close(self) -> None:
        self.sock.close()


def round_trip(mission: Path, personality: str, n: int) -> tuple[float, float]:
    proc, port = start(mission, personality, 1.0, "--no-zenoh")
    peer = Peer(port)
    try:
        peer.send(mav2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        rtts: list[float] = []
        msg = peer.command(512, 245)   # REQUEST_MESSAGE EXTENDED_SYS_STATE: ACK + message
        for _ in range(n):
            t0 = time.perf_counter()
            peer.send(msg)
            while True:
                got = [m for m in peer.recv(1.0) if m.get_type() == "COMMAND_ACK"
                       and m.command == 512]
                if got:
                    rtts.append(time.perf_counter() - t0)
                    break
                if time.perf_counter() - t0 > 1.0:
                    break  # lost: counted as missing
        rtts.sort()
        return statistics.median(rtts) * 1e3, rtts[int(0.99 * (len(rtts) - 1))] * 1e3
    finally:
        peer.close()
        stop(proc)


def telemetry_rate(mission: Path, personality: str, all_streams: bool,
                   seconds: float = 3.0) -> float:
    proc, port = start(mission, personality, 1.0, "--no-zenoh")
    peer = Peer(port)
    try:
        peer.send(mav2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        if all_streams:
            for mid in STREAM_IDS:
                peer.send(peer.command(511, mid, 4000))
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            peer.recv(0.05)
        count = 0
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            count += sum(1 for m in peer.recv(0.05) if m.get_type() != "COMMAND_ACK")
        return count / (time.monotonic() - t0)
    finally:
        peer.close()
        stop(proc)


def sim_rate(mission: Path, personality: str, speed: float, seconds: float = 3.0) -> float:
    """Achieved simulated seconds per wall second divided by the requested K."""
    proc, port = start(mission, personality, speed)
    peer = Peer(port)
    try:
        peer.send(mav2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        peer.send(peer.command(511, 30, 1e6))  # ATTITUDE at 1 Hz sim (capped in wall)
        # Fly, and keep the vehicle pressed against a wall: the worst case for the wall rule
        # (the exact test runs on every step instead of the cached free disk).
        if personality == "ardupilot":
            peer.send(peer.command(176, 1, 4))
        peer.send(peer.command(400, 1, 21196))
        peer.send(peer.command(22, 0, 0, 0, math.nan, 0, 0,
                               1.5 if personality == "ardupilot" else math.nan))
        peer.recv(0.2)
        north, east = WALL_TARGET_NE
        if personality == "ardupilot":
            peer.send(mav2.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, 1, 3576, north, east, -1.5, 0, 0, 0, 0, 0, 0, 0, 0))
        else:
            lat = PX4_HOME[0] + math.degrees(north / 6378137.0)
            lon = PX4_HOME[1] + math.degrees(
                east / (6378137.0 * math.cos(math.radians(PX4_HOME[0]))))
            peer.send(mav2.MAVLink_command_int_message(
                1, 1, 6, 192, 0, 0, -1, 1, 0, math.nan, int(lat * 1e7), int(lon * 1e7), 1.5))
        samples: list[tuple[float, float]] = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds + 0.5:
            for m in peer.recv(0.05):
                if m.get_type() == "ATTITUDE":
                    samples.append((time.monotonic(), m.time_boot_ms / 1000.0))
        samples = [s for s in samples if s[0] - t0 > 0.5]
        (w0, s0), (w1, s1) = samples[0], samples[-1]
        return (s1 - s0) / (w1 - w0) / speed
    finally:
        peer.close()
        stop(proc)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", type=Path, default=REPO / "missions" / "floorplan1.yaml")
    ap.add_argument("--personality", choices=("px4", "ardupilot"), default="px4")
    ap.add_argument("--commands", type=int, default=2000)
    ap.add_argument("--quick", action="store_true", help="fewer commands and speeds")
    args = ap.parse_args()
    n = 300 if args.quick else args.commands
    print(f"fake-autopilot bench: {args.mission.name}, {args.personality}, "
          f"{os.cpu_count()} CPUs, python {sys.version.split()[0]}")
    med, p99 = round_trip(args.mission, args.personality, n)
    print(f"command round trip (COMMAND_LONG -> COMMAND_ACK, {n} sequential): "
          f"median {med:.3f} ms, p99 {p99:.3f} ms  (target < 2 ms median)")
    for all_streams in (False, True):
        rate = telemetry_rate(args.mission, args.personality, all_streams)
        what = "every stream at 250 Hz" if all_streams else "default streams"
        print(f"sustained telemetry ({what}): {rate:.0f} msg/s")
    speeds = [10, 50, 100, 200] if args.quick else [10, 25, 50, 100, 200, 400, 800, 1600]
    best = 0.0
    for k in speeds:
        ratio = sim_rate(args.mission, args.personality, k)
        ok = ratio >= 0.98
        print(f"  --speed {k:>4}: sim runs at {ratio * 100:5.1f} % of K x wall "
              f"({ratio * k:6.1f}x real time) {'ok' if ok else 'falls behind'}")
        if ok:
            best = k
        else:
            break
    print(f"highest --speed keeping the physics step rate (100 Hz sim, flying pressed against "
          f"a wall, Zenoh pose at 20 Hz sim): {best:g}x  (target >= 50x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
