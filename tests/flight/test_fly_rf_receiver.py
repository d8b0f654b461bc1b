"""`companion fly` takes its readings from a real receiver's driver, unchanged: `rf-receiver
pcap:...` replays a capture at its own pace, tagged with the heading and clock of the vehicle
(ATTITUDE from fake-autopilot over MAVLink, as on a real vehicle), with no rf-world anywhere;
the flight log shows the replayed readings, and the flight ends landed."""

from __future__ import annotations

import socket
import uuid
from pathlib import Path

import pytest
import zenoh
from conftest import FP2
from flight_support import FLY_NO_RF_WORLD, Mosquitto, Proc, read_flight_log
from radiotap_captures import Frame, write_capture
from testkit import console_script, free_port

from sar_common.zenoh import RssSample, rss_key, zenoh_config

pytestmark = pytest.mark.timeout(300)

PHONE = "02:00:00:00:00:01"
WINDOW_S = 0.5
STEPS = 6


def window_dbm(k: int) -> int:
    """The power of every frame in window k: integers -90..-74, far below any find."""
    return -90 + k % 17


def test_fly_on_a_replayed_capture(tmp_path: Path, policies: dict[str, Path]) -> None:
    # 10 frames per window, all at the window's power: each window's median is exact.
    frames = [Frame(k * WINDOW_S + 0.02 + j * 0.045, PHONE, window_dbm(k))
              for k in range(int(240 / WINDOW_S)) for j in range(10)]
    capture = write_capture(tmp_path / "phone.pcap", frames)
    uav = f"rx{uuid.uuid4().hex[:6]}"
    z_rx, z_rec = free_port(), free_port()
    mav, att = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
    broker = Mosquitto()
    broker.start()
    procs: list[Proc] = []
    try:
        published: list[RssSample] = []
        recorder = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{z_rec}"]))
        recorder.declare_subscriber(rss_key(uav), lambda s: published.append(
            RssSample.from_json(s.payload.to_bytes())))
        try:
            procs.append(Proc([console_script("rf-receiver"), f"pcap:{capture}", "--realtime",
                               "--uav", uav, "--mac", PHONE, "--window-s", str(WINDOW_S),
                               "--attitude-from", f"mavlink:udpin://127.0.0.1:{att}",
                               "--zenoh-listen", f"tcp/127.0.0.1:{z_rx}",
                               "--zenoh-connect", f"tcp/127.0.0.1:{z_rec}"],
                              tmp_path / "rx.log"))
            procs.append(Proc([console_script("fake-autopilot"), str(FP2), "--personality",
                               "ardupilot", "--speed", "20", "--no-zenoh", "--tlog", "none",
                               "--link", f"udpout://127.0.0.1:{mav}",
                               "--link", f"udpout://127.0.0.1:{att}"], tmp_path / "ap.log"))
            fly = Proc([*FLY_NO_RF_WORLD, "--policy", str(policies["floorplan2"]), "--mission",
                        str(FP2), "--link", f"udpin://127.0.0.1:{mav}", "--backend",
                        "pymavlink", "--uav", uav, "--mqtt", broker.url, "--zenoh-connect",
                        f"tcp/127.0.0.1:{z_rx}", "--out", str(tmp_path / "out"),
                        "--max-steps", str(STEPS), "--samples", "1",
                        "--connect-timeout-s", "60"], tmp_path / "fly.log")
            procs.append(fly)
            code = fly.wait(240)
        finally:
            recorder.close()
        logs = sorted((tmp_path / "out").glob("*/flight.jsonl"))
        assert logs, fly.text()[-3000:]
        log = read_flight_log(logs[-1])
    finally:
        for p in reversed(procs):
            p.stop()
        broker.stop()
    context = fly.text()[-3000:] + procs[0].text()[-2000:]
    assert code == 1, context   # the step budget spent: nothing found in this capture
    steps = [r for r in log if r["kind"] == "step"]
    assert len(steps) == STEPS, context
    written = {window_dbm(k) for k in range(17)}
    readings = [r["rss_dbm"] for r in steps]
    assert all(v in written for v in readings), readings
    # The same values the receiver published (a test subscriber saw them too), on the
    # autopilot's clock (ATTITUDE's time_boot_ms) and with its heading.
    assert set(readings) <= {s.rss_dbm for s in published}
    assert all(s.tx_id == PHONE and s.count == 10 for s in published)
    assert log[-1]["kind"] == "end", log[-1]
    assert any(r["kind"] == "land" for r in log), [r["kind"] for r in log]
