"""Benchmark of the companion's MAVLink input (`companion.flight.mavwire.Wire`) on loopback UDP.

Prints the median, over `--runs` runs, of datagrams per second the wire takes in and decodes:
  1. garbage: random bytes, and the vehicle's frames with one byte changed or cut short;
  2. the vehicle's LOCAL_POSITION_NED, each checked by the telemetry gate.
A run sends `--datagrams` datagrams, then a vehicle heartbeat, and times until the wire has
seen it (so every datagram before it was read; the kernel may drop some of a burst: the rate
counts only those read, through the raw-input hook the MAVSDK backend uses).

Usage: .venv/bin/python bench/bench_wire_input.py [--datagrams N] [--runs R]
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import random
import socket
import statistics
import time

from pymavlink.dialects.v20 import ardupilotmega as mav2

from companion.flight.mavwire import LinkUrl, Wire


def garbage(rng: random.Random, frame: bytes) -> bytes:
    """Random bytes, or the vehicle's `frame` with one byte changed or cut short."""
    kind = rng.random()
    if kind < 0.4:
        return rng.randbytes(rng.randint(1, 280))
    if kind < 0.7:
        out = bytearray(frame)
        out[rng.randrange(len(out))] ^= rng.randint(1, 255)
        return bytes(out)
    return frame[:rng.randrange(1, len(frame))]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def one_run(kind: str, n: int, seed: int) -> float:
    """Datagrams per second the wire read in one run."""
    port = free_udp_port()
    wire = Wire(LinkUrl.parse(f"udpin://127.0.0.1:{port}"), logger=logging.getLogger("bench"))
    wire.open()
    rng = random.Random(seed)
    vehicle = mav2.MAVLink(None, 1, 1)
    if kind == "garbage":
        frame = bytes(mav2.MAVLink_local_position_ned_message(5, 1.0, 2.0, -1.5, 0, 0, 0)
                      .pack(vehicle))
        payloads = [garbage(rng, frame) for _ in range(n)]
    else:
        payloads = [bytes(mav2.MAVLink_local_position_ned_message(
            10 * i, 0.001 * i, 0.0, -1.5, 0.1, 0, 0).pack(vehicle)) for i in range(n)]
    done = bytes(mav2.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3).pack(vehicle))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
    received = 0

    def counting(data: bytes) -> None:   # the raw-input hook MAVSDK uses: every datagram
        nonlocal received
        received += 1
    wire.on_raw = counting
    t0 = time.perf_counter()
    for i, p in enumerate(payloads):
        sock.sendto(p, ("127.0.0.1", port))
        if i % 200 == 0:
            await asyncio.sleep(0)   # let the wire read, as a flood meets a running loop
    for _ in range(600):   # the burst may have filled the socket's buffer: again until seen
        sock.sendto(done, ("127.0.0.1", port))
        try:
            await wire.wait_for(lambda: wire.state.heartbeat_mono is not None, 0.05, "it")
            break
        except TimeoutError:
            continue
    elapsed = time.perf_counter() - t0
    sock.close()
    wire.close()
    return received / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datagrams", type=int, default=20_000)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    print(f"companion MAVLink input, {args.datagrams} datagrams a run, {args.runs} runs")
    for kind in ("garbage", "positions"):
        rates = [asyncio.run(one_run(kind, args.datagrams, seed)) for seed in range(args.runs)]
        print(f"  {kind:9s}: median {statistics.median(rates):9.0f} datagrams/s "
              f"(min {min(rates):.0f}, max {max(rates):.0f})")


if __name__ == "__main__":
    main()
