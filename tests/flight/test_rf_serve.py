"""`rf-world serve` as a real process on loopback Zenoh: exact-pose RSS, seeding, bad input."""

from __future__ import annotations

import re
import threading
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml
import zenoh
from flight_support import Proc
from testkit import PY, REPO, free_port, wait_until

from rf_world.mission import load_mission
from rf_world.radio import RadioScene
from sar_common.zenoh import Pose, RssSample, alive_key, pose_key, rss_key, zenoh_config

MISSION = REPO / "missions" / "floorplan2.yaml"


def serve_cmd(mission: Path, uav: str, port: int, *extra: str) -> list[str]:
    return [PY, "-m", "rf_world.serve", str(mission), "--uav", uav,
            "--zenoh-connect", f"tcp/127.0.0.1:{port}", *extra]


class Harness:
    """The autopilot's side (poses out) and the companion's side (RSS in) in one session."""

    def __init__(self, port: int, uav: str) -> None:
        self.session = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
        self.uav = uav
        self.samples: list[RssSample] = []
        self.alive = threading.Event()
        self._sub = self.session.declare_subscriber(
            rss_key(uav), lambda s: self.samples.append(RssSample.from_json(
                s.payload.to_bytes())))
        self._live = self.session.liveliness().declare_subscriber(
            alive_key(uav, "rf-world"), lambda s: self.alive.set()
            if s.kind == zenoh.SampleKind.PUT else self.alive.clear(), history=True)
        self.pub = self.session.declare_publisher(pose_key(uav))

    def pose(self, seq: int, x: float, y: float, heading: float) -> RssSample:
        n = len(self.samples)
        self.pub.put(Pose(t=seq * 0.05, seq=seq, x=x, y=y, z=1.5, heading_deg=heading).to_json())
        wait_until(lambda: len(self.samples) > n, 10, f"the RSS answer to pose {seq}")
        return self.samples[-1]

    def close(self) -> None:
        self.session.close()


def test_rss_at_the_exact_pose_and_bad_poses_dropped(tmp_path: Path) -> None:
    uav, port = f"t{uuid.uuid4().hex[:6]}", free_port()
    h = Harness(port, uav)
    proc = Proc(serve_cmd(MISSION, uav, port, "--silence-s", "0.3"), tmp_path / "serve.log")
    try:
        assert h.alive.wait(60), proc.text()
        wait_until(lambda: "no pose has arrived" in proc.text(), 10, "the no-pose log line")
        scene = RadioScene(load_mission(MISSION))
        for seq, (x, y, hd) in enumerate([(5.3, 5.7, 33.0), (5.3, 5.7, 213.0), (40.2, 30.9, 0)]):
            got = h.pose(seq, x, y, hd)
            want = float(scene.rss_dbm([[x, y, 1.5]], [hd])[0])
            if want < scene.mission.uav.receiver.sensitivity_dbm:
                assert got.rss_dbm is None  # no signal
            else:
                assert got.rss_dbm == pytest.approx(want, abs=1e-9)
            assert (got.heading_deg, got.antenna, got.frequency_hz) == (hd, "directional", 2.4e9)
            assert got.t == pytest.approx(seq * 0.05)
        # Malformed poses are dropped and the service carries on: the next good pose (after
        # them on the same publisher, so handled after them) is answered as the 4th sample.
        for junk in (b"{", b'{"t": 1}', b'{"t":1,"seq":1,"x":"a","y":0,"z":0,"heading_deg":0}'):
            h.pub.put(junk)
        assert h.pose(9, 6.0, 6.0, 90.0).seq == 4
        assert proc.proc.poll() is None
    finally:
        proc.stop()
        h.close()
    assert proc.proc.returncode == 0, proc.text()
    # Its closing counters: 4 poses answered, 3 malformed ones dropped.
    counts = re.search(r"(\d+) poses, (\d+) samples published, (\d+) malformed dropped",
                       proc.text())
    assert counts is not None and counts.groups() == ("4", "4", "3"), proc.text()[-500:]


def test_noise_is_seeded(tmp_path: Path) -> None:
    data = yaml.safe_load(MISSION.read_text())
    data["radio"].update(noise_db=2.0, fading="rician")
    data["victim"]["frequency_hz"] = 2.4e9
    noisy = tmp_path / "noisy.yaml"
    noisy.write_text(yaml.safe_dump(data))
    poses = [(5.0 + 0.5 * i, 5.0, 90.0) for i in range(6)]
    runs = []
    for seed in (7, 7, 8):
        uav, port = f"t{uuid.uuid4().hex[:6]}", free_port()
        h = Harness(port, uav)
        proc = Proc(serve_cmd(noisy, uav, port, "--seed", str(seed)), tmp_path / f"s{seed}.log")
        try:
            assert h.alive.wait(60), proc.text()
            runs.append([h.pose(i, x, y, hd).rss_dbm for i, (x, y, hd) in enumerate(poses)])
        finally:
            proc.stop()
            h.close()
    scene = RadioScene(load_mission(noisy))
    rng = np.random.default_rng(7)
    scene.rss_dbm([[5.0, 5.0, 1.5]], [0.0], rng=np.random.default_rng(0))  # warm-up: own rng
    want = [float(scene.rss_dbm([[x, y, 1.5]], [hd], rng=rng)[0]) for x, y, hd in poses]
    assert runs[0] == pytest.approx(want, abs=1e-9)
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]
    assert np.std(np.array(runs[0]) - scene.rss_dbm([[x, y, 1.5] for x, y, _ in poses],
                                                    [hd for *_, hd in poses])) > 0.1


def test_bad_mission_is_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n")
    proc = Proc([PY, "-m", "rf_world.serve", str(bad)], tmp_path / "bad.log")
    assert proc.wait(60) == 2
    assert "bad.yaml" in proc.text()
    proc.stop()


def test_liveliness_token_goes_away_on_stop(tmp_path: Path) -> None:
    uav, port = f"t{uuid.uuid4().hex[:6]}", free_port()
    h = Harness(port, uav)
    proc = Proc(serve_cmd(MISSION, uav, port), tmp_path / "serve.log")
    try:
        assert h.alive.wait(60), proc.text()
        proc.stop()
        wait_until(lambda: not h.alive.is_set(), 10, "the liveliness token to go")
    finally:
        proc.stop()
        h.close()
