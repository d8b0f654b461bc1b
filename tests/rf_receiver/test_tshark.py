"""Three phones' probe requests: the receiver's readings on Zenoh have the same values and
counts as Debian's tshark, an independent radiotap parser, reads from the same file
(`tshark -T fields -e radiotap.dbm_antsignal -e wlan.sa`). Skipped when tshark is absent."""

from __future__ import annotations

import math
import random
import shutil
import statistics
import subprocess
import uuid
from collections import Counter, defaultdict
from pathlib import Path

import pytest
from radiotap_captures import AP, PHONES, Frame, write_capture
from rx_support import RssRecorder
from test_replay import replay
from testkit import free_port

TSHARK = shutil.which("tshark")
pytestmark = [pytest.mark.timeout(180),
              pytest.mark.skipif(TSHARK is None, reason="tshark is not installed "
                                 "(apt-get install tshark)")]


def tshark_rows(capture: Path) -> list[tuple[float, int, str]]:
    """(time since the first frame, dBm, sender) of every probe request, as tshark reads it."""
    assert TSHARK is not None
    out = subprocess.run([TSHARK, "-r", str(capture), "-n", "-Y", "wlan.fc.type_subtype == 4",
                          "-T", "fields", "-e", "frame.time_relative",
                          "-e", "radiotap.dbm_antsignal", "-e", "wlan.sa"],
                         capture_output=True, text=True, timeout=120, check=True)
    rows = []
    for line in out.stdout.splitlines():
        t, dbm, sa = line.split("\t")
        rows.append((float(t), int(dbm.split(",")[0]), sa))
    return rows


def test_three_phones_as_tshark_reads_them(tmp_path: Path) -> None:
    rng = random.Random(3)
    frames = [Frame(0.0, AP, -30, "beacon")]
    for n, mac in enumerate(PHONES):
        t = 0.05 + 0.3 * n
        while t < 40:
            burst = rng.randint(1, 5)
            frames += [Frame(t + j * 0.011, mac, rng.randint(-90, -35)) for j in range(burst)]
            t += rng.uniform(0.4, 2.5)
    frames.sort(key=lambda f: f.t)
    capture = write_capture(tmp_path / "three-phones.pcap", frames)
    window = 1.0

    rows = tshark_rows(capture)
    assert Counter(sa for _, _, sa in rows) == Counter(f.mac for f in frames if f.counts)
    by_window: dict[tuple[int, str], list[int]] = defaultdict(list)
    for t, dbm, sa in rows:
        by_window[(math.floor(t / window), sa)].append(dbm)

    port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
    n_windows = math.floor(frames[-1].t / window) + 1
    with RssRecorder(port, uav) as rec:
        out = replay(capture, port, uav, "--fast", "--window-s", str(window),
                     *[a for mac in PHONES for a in ("--mac", mac)])
        assert out.returncode == 0, out.stdout + out.stderr
        samples = rec.wait_for(n_windows * len(PHONES), 30)
    assert len(samples) == n_windows * len(PHONES)
    for s in samples:
        values = by_window.get((round(s.t / window) - 1, str(s.tx_id)), [])
        assert s.count == len(values), s
        assert s.rss_dbm == (statistics.median(values) if values else None), s
    per_phone = Counter[str]()
    for s in samples:
        per_phone[str(s.tx_id)] += s.count or 0
    assert per_phone == Counter(sa for _, _, sa in rows)
