"""BLE advertising as a second source: advertisements go through the same sender rules,
calibration, windows and payload as Wi-Fi frames; without the extra or without BlueZ the
receiver says so and exits 2. (No adapter is scanned here: CI has none.)"""

from __future__ import annotations

import importlib.util
import logging
import subprocess
from pathlib import Path

import pytest
from testkit import PY

from rf_receiver.config import FrameRules, ReceiverConfig
from rf_receiver.frames import Advert
from rf_receiver.service import receive
from rf_receiver.sources import Captured, Tick
from sar_common.zenoh import RssSample

WATCH, PHONE = "C0:FF:EE:00:00:01", "5A:00:00:00:00:02"


def test_adverts_make_readings_like_frames() -> None:
    events: list[Captured | Tick] = [
        Captured(100.0, Advert(PHONE, -60)), Captured(100.3, Advert(PHONE, -64)),
        Captured(100.4, Advert(WATCH, -40)), Captured(100.6, Advert(PHONE, -62)),
        Tick(101.2), Captured(102.1, Advert(PHONE, -70)), Tick(102.9)]  # the end closes [102, 103)
    out: list[RssSample] = []
    rules = FrameRules(ignore=frozenset({WATCH.lower()}), offset_db=-1.0)
    stats = receive(events, config=ReceiverConfig(window_s=1.0, rules=rules,
                                                  frequency_hz=2.44e9, vehicle_clock=False),
                    publish=out.append, logger=logging.getLogger("test.ble"))
    assert [(s.t, s.tx_id, s.rss_dbm, s.count) for s in out] == [
        (1.0, PHONE.lower(), -63.0, 3), (2.0, PHONE.lower(), None, 0),
        (3.0, PHONE.lower(), -71.0, 1)]
    assert {s.frequency_hz for s in out} == {2.44e9}
    assert stats.frames == 5 and stats.heard == 4 and sum(stats.dropped.values()) == 1


def run_ble(*prelude: str) -> subprocess.CompletedProcess[str]:
    code = "; ".join([*prelude, "from rf_receiver.cli import main",
                      "sys.exit(main(['ble:hci0']))"])
    return subprocess.run([PY, "-c", f"import sys; {code}"], capture_output=True, text=True,
                          timeout=60)


def test_without_the_extra_the_message_names_it() -> None:
    out = run_ble("sys.modules['bleak'] = None")
    assert out.returncode == 2, out.stdout + out.stderr
    assert "pip install 'uav-rf-sar[ble]'" in out.stdout and "Traceback" not in out.stderr


@pytest.mark.skipif(importlib.util.find_spec("bleak") is None, reason="the ble extra is absent")
@pytest.mark.skipif(Path("/run/dbus/system_bus_socket").exists()
                    or Path("/var/run/dbus/system_bus_socket").exists(),
                    reason="a D-Bus system bus is there: BlueZ may answer")
def test_without_bluez_the_message_names_it() -> None:
    out = run_ble()
    assert out.returncode == 2, out.stdout + out.stderr
    assert "ble:hci0: BlueZ is not reachable" in out.stdout and "Traceback" not in out.stderr
