"""rf-receiver's replay: frames per second through the reader and the windows (in process, no
Zenoh), and the whole `rf-receiver pcap:FILE --fast` on a 10-minute capture of three idle phones
(a burst of probe requests every 1-4 s each), medians of --runs runs.

    python bench/bench_rf_receiver.py --runs 3
"""

from __future__ import annotations

import argparse
import logging
import random
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from scapy.layers.dot11 import Dot11, Dot11Elt, Dot11ProbeReq, RadioTap
from scapy.utils import RawPcapWriter

from rf_receiver.config import ReceiverConfig
from rf_receiver.service import receive
from rf_receiver.sources import capture_file
from sar_common.zenoh import RssSample

PHONES = ("02:00:00:00:00:01", "02:00:00:00:00:02", "02:00:00:00:00:03")


def write_ten_minutes(path: Path, seed: int = 7) -> int:
    """Three phones' probe bursts over 600 s; the number of frames written."""
    rng = random.Random(seed)
    frames: list[tuple[float, str, int]] = []
    for mac in PHONES:
        t = rng.uniform(0, 3)
        while t < 600:
            frames += [(t + j * 0.02, mac, rng.randint(-85, -45)) for j in range(4)]
            t += rng.uniform(1.0, 4.0)
    frames.sort()
    cache: dict[tuple[str, int], bytes] = {}
    with RawPcapWriter(str(path), linktype=127) as w:
        w.write_header(None)
        for t, mac, dbm in frames:
            data = cache.get((mac, dbm))
            if data is None:
                data = cache[(mac, dbm)] = bytes(
                    RadioTap(present="Flags+Channel+dBm_AntSignal", dBm_AntSignal=dbm,
                             ChannelFrequency=2437, ChannelFlags="2GHz+CCK") /
                    Dot11(type=0, subtype=4, addr1="ff:ff:ff:ff:ff:ff", addr2=mac,
                          addr3="ff:ff:ff:ff:ff:ff") / Dot11ProbeReq() / Dot11Elt(ID=0, info=b""))
            sec = int(1_700_000_000 + t)
            w.write_packet(data, sec=sec, usec=int((1_700_000_000 + t - sec) * 1e6))
    return len(frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        capture = Path(tmp) / "ten-minutes.pcap"
        n = write_ten_minutes(capture)
        print(f"capture: {n} frames over 600 s, {capture.stat().st_size} bytes")
        log = logging.getLogger("bench")
        core, cpu, whole = [], [], []
        for _ in range(args.runs):
            published: list[RssSample] = []
            t0, c0 = time.perf_counter(), time.process_time()
            receive(capture_file(capture, paced=False, stop=threading.Event()),
                    config=ReceiverConfig(window_s=1.0, vehicle_clock=False),
                    publish=published.append, logger=log)
            core.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            t0 = time.perf_counter()
            subprocess.run([str(Path(sys.executable).parent / "rf-receiver"), f"pcap:{capture}",
                            "--fast", "--window-s", "1", "--log-level", "WARNING"], check=True,
                           capture_output=True)
            whole.append(time.perf_counter() - t0)
        print(f"in process: median {statistics.median(core):.2f} s wall, "
              f"{statistics.median(cpu):.2f} s CPU, {n / statistics.median(cpu):.0f} frames/s "
              f"of CPU ({len(published)} samples)")
        print(f"rf-receiver --fast (start-up, Zenoh included): median "
              f"{statistics.median(whole):.2f} s for 600 s of capture")


if __name__ == "__main__":
    main()
