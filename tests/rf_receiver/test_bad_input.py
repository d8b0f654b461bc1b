"""Bad input to rf-receiver: a clear message naming what was wrong, exit 2 at the start, or the
damaged frames counted and dropped while the rest is published; never a traceback."""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from pathlib import Path

import pytest
from radiotap_captures import PHONES, Frame, frame_bytes, write_capture
from rx_support import RssRecorder, expected_readings
from scapy.layers.l2 import Ether
from scapy.utils import wrpcap
from test_replay import as_rows, replay
from testkit import console_script, free_port

pytestmark = pytest.mark.timeout(120)

PCAP_HEADER, RECORD_HEADER = 24, 16   # the pcap file format's fixed headers (bytes)


def run(*args: str, uid: int | None = None) -> subprocess.CompletedProcess[str]:
    cmd = [console_script("rf-receiver"), *args]
    if uid is not None:   # an unprivileged user: no CAP_NET_RAW
        cmd = [str(shutil.which("setpriv")), f"--reuid={uid}", f"--regid={uid}",
               "--clear-groups", *cmd]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def assert_refused(out: subprocess.CompletedProcess[str], *needles: str) -> None:
    text = out.stdout + out.stderr
    assert out.returncode == 2, text
    for needle in needles:
        assert needle in text, (needle, text)
    assert "Traceback" not in text


def test_files_that_are_not_radiotap_captures(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.pcap"
    garbage.write_bytes(b"this is not a capture file, only text" * 3)
    assert_refused(run(f"pcap:{garbage}"), str(garbage), "not a pcap or pcapng capture")
    empty = tmp_path / "empty.pcap"
    empty.write_bytes(b"")
    assert_refused(run(f"pcap:{empty}"), "not a pcap or pcapng capture")
    assert_refused(run(f"pcap:{tmp_path / 'missing.pcap'}"), "missing.pcap: no such file")
    assert_refused(run(f"pcap:{tmp_path}"), "is a directory")
    ethernet = tmp_path / "managed.pcap"
    wrpcap(str(ethernet), [Ether(src="02:00:00:00:00:01") / b"payload"])
    assert_refused(run(f"pcap:{ethernet}"), "link type 1 is not radiotap",
                   "monitor-mode interface")


def test_a_capture_cut_short_keeps_what_came_before(tmp_path: Path) -> None:
    frames = [Frame(0.1 + i * 0.1, PHONES[0], -50 - i) for i in range(10)]
    whole = write_capture(tmp_path / "whole.pcap", frames).read_bytes()
    last = RECORD_HEADER + len(frame_bytes(frames[-1]))
    assert len(whole) == PCAP_HEADER + 10 * last
    expected = expected_readings(frames[:-1], 10.0)
    for name, cut, needle in (
            ("in-record-header", len(whole) - last + 8, "bytes after the last whole record"),
            ("in-radiotap", len(whole) - last + RECORD_HEADER + 6,
             "truncated or corrupt frame")):
        capture = tmp_path / f"{name}.pcap"
        capture.write_bytes(whole[:cut])
        port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
        with RssRecorder(port, uav) as rec:
            out = replay(capture, port, uav, "--fast", "--window-s", "10")
            text = out.stdout + out.stderr
            assert out.returncode == 0, text
            samples = rec.wait_for(1, 30)
        assert as_rows(samples, 10.0) == expected, name
        assert needle in text and "Traceback" not in text, (name, text)


def test_interfaces_that_cannot_be_read() -> None:
    assert_refused(run("wifi:nosuch0"), "wifi:nosuch0: no such network interface")
    if os.geteuid() == 0:
        assert_refused(run("wifi:lo"), "wifi:lo: not in monitor mode", "iw dev lo set type "
                       "monitor")


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None,
                    reason="needs root and setpriv to run as an unprivileged user")
def test_missing_permission_is_named() -> None:
    assert_refused(run("wifi:lo", uid=65534), "root or the CAP_NET_RAW capability")


@pytest.mark.parametrize(("args", "needle"), [
    (("usb:x",), "expected wifi:IFACE, pcap:FILE or ble:ADAPTER"),
    (("ble:hci0", "--fast"), "--fast replays a capture"),
    (("ble:hci0", "--radiotap-antenna", "1"), "--radiotap-antenna is for Wi-Fi"),
    (("wifi:wlan0", "--fast"), "--fast replays a capture"),
    (("pcap:x", "--mac", "zz:00"), "--mac/--ignore: not a MAC address"),
    (("pcap:x", "--mac", PHONES[0], "--ignore", PHONES[0]), "both kept and ignored"),
    (("pcap:x", "--window-s", "0"), "--window-s must be > 0"),
    (("pcap:x", "--window-s", "5", "--forget-s", "1"), "--forget-s 1 is shorter"),
    (("pcap:x", "--offset-db", "nan"), "--offset-db must be finite"),
    (("pcap:x", "--radiotap-antenna", "300"), "antenna index must be 0..255"),
    (("pcap:x", "--attitude-from", "serial"), "--attitude-from: expected none, zenoh or "
                                               "mavlink:URL"),
    (("pcap:x", "--attitude-from", "mavlink:sctp://x:1"), "--attitude-from mavlink:sctp://x:1"),
    (("pcap:x", "--mavlink-signing-key", "/no/key"), "needs --attitude-from mavlink"),
    (("pcap:x", "--log-level", "loud"), "--log-level"),
])
def test_bad_flags_are_exit_2(args: tuple[str, ...], needle: str) -> None:
    assert_refused(run(*args), needle)
