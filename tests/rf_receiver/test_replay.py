"""`rf-receiver pcap:FILE` end to end: captures written by the test with known powers, senders
and timing, replayed through Zenoh on loopback to a real subscriber, the readings checked
against the written values (median and count per sender per window, null when silent)."""

from __future__ import annotations

import math
import random
import subprocess
import time
import uuid
from pathlib import Path

import pytest
from radiotap_captures import AP, PHONES, Frame, write_capture
from rx_support import RssRecorder, expected_readings
from testkit import console_script, free_port

from sar_common.zenoh import RssSample

pytestmark = pytest.mark.timeout(180)


def replay(capture: Path, port: int, uav: str, *extra: str,
           timeout_s: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([console_script("rf-receiver"), f"pcap:{capture}", "--uav", uav,
                           "--zenoh-connect", f"tcp/127.0.0.1:{port}",
                           "--wait-subscriber-s", "30", *extra],
                          capture_output=True, text=True, timeout=timeout_s)


def as_rows(samples: list[RssSample], window_s: float) -> list[tuple[int, str, float | None, int]]:
    """(window index, sender, dBm, count) from the capture-clock `t` of --fast samples."""
    return sorted((round(s.t / window_s) - 1, str(s.tx_id), s.rss_dbm, int(s.count or 0))
                  for s in samples)


def mixed_schedule(seed: int) -> list[Frame]:
    """Two phones (probes and data) and an AP, plus frames a receiver must drop, over 6 s."""
    rng = random.Random(seed)
    frames = [Frame(0.0, AP, -40, "beacon")]
    for i in range(60):
        t = 0.013 + i * 0.1
        frames.append(Frame(t, PHONES[0], rng.randint(-80, -40)))
        if i % 3 == 0:
            frames.append(Frame(t + 0.031, PHONES[1], rng.randint(-90, -50), "data"))
        if i % 10 == 5:
            frames += [Frame(t + 0.05, AP, -35, "beacon"), Frame(t + 0.052, AP, -30, "ack"),
                       Frame(t + 0.054, PHONES[0], -20, "nopower"),
                       Frame(t + 0.056, PHONES[0], -21, "badfcs"),
                       Frame(t + 0.058, PHONES[1], -22, "garbage")]
    # A silence for PHONES[1] in the last second: its windows there are null.
    frames = [f for f in frames if not (f.mac == PHONES[1] and f.t > 5.0)]
    return sorted(frames, key=lambda f: f.t)


def test_the_readings_are_the_written_values(tmp_path: Path) -> None:
    frames = mixed_schedule(seed=1)
    capture = write_capture(tmp_path / "two-phones.pcap", frames)
    port, uav, window = free_port(), f"rx{uuid.uuid4().hex[:6]}", 0.5
    expected = expected_readings(frames, window, offset_db=1.5)
    with RssRecorder(port, uav) as rec:
        out = replay(capture, port, uav, "--fast", "--window-s", str(window),
                     "--offset-db", "1.5", "--heading-deg", "90", "--antenna", "directional")
        assert out.returncode == 0, out.stdout + out.stderr
        samples = rec.wait_for(len(expected), 30)
    assert as_rows(samples, window) == expected
    assert any(r[2] is None for r in expected) and any(r[2] is not None for r in expected)
    assert {s.heading_deg for s in samples} == {90.0}
    assert {s.antenna for s in samples} == {"directional"}
    assert {s.frequency_hz for s in samples} == {2.437e9}
    assert [s.seq for s in samples] == list(range(1, len(samples) + 1))
    # Each kind of bad frame was counted and named, and nothing crashed.
    log = out.stdout + out.stderr
    for meaning in ("radiotap header without dBm_AntSignal", "frame check sequence failed",
                    "truncated or corrupt frame", "control frame or an access point's"):
        assert meaning in log, meaning
    assert "Traceback" not in log


def test_mac_filter_and_ignore_list(tmp_path: Path) -> None:
    frames = mixed_schedule(seed=2)
    capture = write_capture(tmp_path / "c.pcap", frames)
    window = 1.0
    for flags, macs in ((("--mac", PHONES[1].upper()), (PHONES[1],)),
                        (("--ignore", PHONES[1]), (PHONES[0],))):
        port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
        expected = expected_readings(frames, window, macs=macs)
        with RssRecorder(port, uav) as rec:
            out = replay(capture, port, uav, "--fast", "--window-s", "1", *flags)
            assert out.returncode == 0, out.stdout + out.stderr
            samples = rec.wait_for(len(expected), 30)
        assert as_rows(samples, window) == expected, flags


def test_a_followed_phone_never_heard_is_null_in_every_window(tmp_path: Path) -> None:
    frames = [Frame(0.1 + i * 0.2, PHONES[0], -60 - i % 7) for i in range(20)]
    capture = write_capture(tmp_path / "c.pcap", frames)
    port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
    with RssRecorder(port, uav) as rec:
        out = replay(capture, port, uav, "--fast", "--window-s", "1", "--mac", PHONES[2])
        assert out.returncode == 0, out.stdout + out.stderr
        samples = rec.wait_for(4, 30)
    assert [(s.tx_id, s.rss_dbm, s.count) for s in samples] == [(PHONES[2], None, 0)] * 4


def test_radiotap_antenna_choice(tmp_path: Path) -> None:
    frames = [Frame(0.1 + i * 0.1, PHONES[0], -50 - (i % 2) * 20, antenna=i % 2)
              for i in range(10)]
    capture = write_capture(tmp_path / "c.pcap", frames)
    port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
    with RssRecorder(port, uav) as rec:
        out = replay(capture, port, uav, "--fast", "--window-s", "10",
                     "--radiotap-antenna", "1")
        assert out.returncode == 0, out.stdout + out.stderr
        samples = rec.wait_for(1, 30)
    assert [(s.rss_dbm, s.count) for s in samples] == [(-70.0, 5)]


def test_ten_minutes_replayed_fast_in_seconds(tmp_path: Path) -> None:
    """Three idle phones (a burst of probe requests every few seconds) for 600 s."""
    rng = random.Random(7)
    frames = []
    for mac in PHONES:
        t = rng.uniform(0, 3)
        while t < 600:
            frames += [Frame(t + j * 0.02, mac, rng.randint(-85, -45)) for j in range(4)]
            t += rng.uniform(1.0, 4.0)
    frames.sort(key=lambda f: f.t)
    capture = write_capture(tmp_path / "ten-minutes.pcap", frames)
    port, uav, window = free_port(), f"rx{uuid.uuid4().hex[:6]}", 1.0
    expected = expected_readings(frames, window)
    with RssRecorder(port, uav) as rec:
        t0 = time.monotonic()
        out = replay(capture, port, uav, "--fast", "--window-s", "1")
        took = time.monotonic() - t0
        assert out.returncode == 0, out.stdout + out.stderr
        samples = rec.wait_for(len(expected), 30)
    assert frames[-1].t > 599 and len(frames) > 1500
    assert as_rows(samples, window) == expected
    assert took < 60, f"{took:.1f} s for a 600 s capture"  # seconds, not minutes (2 loaded cores)


def test_realtime_replay_keeps_the_capture_pace(tmp_path: Path) -> None:
    frames = [Frame(i * 0.1, PHONES[0], -50 - i % 5) for i in range(31)]   # 3 s
    capture = write_capture(tmp_path / "c.pcap", frames)
    port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
    with RssRecorder(port, uav) as rec:
        t0 = time.monotonic()
        out = replay(capture, port, uav, "--realtime", "--window-s", "0.5")
        took = time.monotonic() - t0
        assert out.returncode == 0, out.stdout + out.stderr
        samples = rec.wait_for(7, 30)
    assert took >= 3.0
    assert [(s.rss_dbm, s.count) for s in samples] == \
        [(r[2], r[3]) for r in expected_readings(frames, 0.5)]
    # No vehicle clock given: `t` is the capture's, window ends 0.5, 1.0, ...
    assert [s.t for s in samples] == pytest.approx([0.5 * (k + 1) for k in range(7)])
    assert all(math.isfinite(s.heading_deg) for s in samples)
