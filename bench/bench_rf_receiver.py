"""rf-receiver's replay: frames per second through the reader and the windows (in process, no
Zenoh), and the whole `rf-receiver pcap:FILE --fast` on a 10-minute capture of three idle phones
(a burst of probe requests every 1-4 s each), medians of --runs runs.

    python bench/bench_rf_receiver.py --runs 3 --plot docs/rf_receiver/replay.png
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
    ap.add_argument("--plot", type=Path, default=None,
                    help="also draw the readings published, per phone per window (PNG)")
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
        if args.plot is not None:
            plot(published, args.plot)
            print(f"plot: {args.plot}")


def plot(samples: list[RssSample], path: Path) -> None:
    """Each phone's window medians over the first two minutes of the capture; a window with no
    frame is a gap (null)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True,
                                      height_ratios=(3, 1))
    for i, phone in enumerate(PHONES):
        mine = [s for s in samples if s.tx_id == phone and s.t <= 120.0]
        t = [s.t for s in mine]
        top.plot(t, [float("nan") if s.rss_dbm is None else s.rss_dbm for s in mine],
                 ".-", ms=3, lw=0.6, label=phone)
        bottom.step(t, [(s.count or 0) + 5 * i for s in mine], lw=0.6, where="pre")
    top.set_ylabel("median RSS per 1 s window (dBm)")
    top.set_title("rf-receiver --fast: three idle phones' probe requests, first 2 of 10 "
                  "minutes (gaps: null, no frame in the window)", fontsize=10)
    top.legend(loc="lower right", fontsize=8)
    bottom.set_ylabel("frames (offset 5 per phone)")
    bottom.set_xlabel("capture time (s)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
