"""`rf-world serve` with several victims, a real process on loopback Zenoh: per id, per pose."""

from __future__ import annotations

import json
import subprocess
import threading
import uuid
from pathlib import Path
from typing import Any

import pytest
import yaml
import zenoh
from rf_support import Process, small_mission
from testkit import PY, REPO, free_port, wait_until

from rf_world.mission import Mission, load_mission
from rf_world.radio import RadioScene
from rf_world.victim_flags import with_victim_flags
from sar_common.zenoh import Pose, RssSample, alive_key, pose_key, rss_key, zenoh_config

TODAY_KEYS = {"t", "seq", "rss_dbm", "frequency_hz", "heading_deg", "antenna"}


def write(tmp_path: Path, mission: Mission) -> Path:
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(mission.model_dump(mode="json", by_alias=True)),
                    encoding="utf-8")
    return path


class Drone:
    """The autopilot's side (poses out) and the companion's side (raw RSS payloads in)."""

    def __init__(self, port: int, uav: str) -> None:
        self.session = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
        self.payloads: list[dict[str, Any]] = []
        self.alive = threading.Event()
        self._sub = self.session.declare_subscriber(
            rss_key(uav), lambda s: self.payloads.append(json.loads(s.payload.to_bytes())))
        self._live = self.session.liveliness().declare_subscriber(
            alive_key(uav, "rf-world"), lambda s: self.alive.set()
            if s.kind == zenoh.SampleKind.PUT else None, history=True)
        self.pub = self.session.declare_publisher(pose_key(uav))

    def pose(self, seq: int, x: float, y: float, heading: float, answers: int
             ) -> list[dict[str, Any]]:
        n = len(self.payloads)
        self.pub.put(Pose(t=seq * 0.05, seq=seq, x=x, y=y, z=1.5, heading_deg=heading).to_json())
        wait_until(lambda: len(self.payloads) >= n + answers, 10, f"the answers to pose {seq}")
        return self.payloads[n:n + answers]

    def close(self) -> None:
        self.session.close()


def serve(tmp_path: Path, mission: Path, uav: str, port: int, *flags: str) -> Process:
    return Process([PY, "-m", "rf_world.serve", str(mission), "--uav", uav, "--seed", "3",
                    "--zenoh-connect", f"tcp/127.0.0.1:{port}", *flags], tmp_path / "serve.log")


def test_three_victims_one_sample_per_id_per_pose(tmp_path: Path) -> None:
    busy = {"frames_per_s": 40.0, "airtime_s": 1.3e-3}   # heard in most 50 ms steps
    mission = small_mission().with_changes(victims=(
        {"id": "mac-a", "position": (14.0, 11.0), "traffic": busy},
        {"id": "second", "position": (5.0, 12.0), "traffic": busy},
        {"id": "third", "position": (10.0, 4.0), "traffic": busy, "frequency_hz": 2.412e9}))
    flags = ["--victim", "aa:bb@15,11", "--victim", "5,13", "--victim", "9,4"]
    truth = with_victim_flags(mission, flags[1::2])
    assert truth.victim_ids() == ("aa:bb", "second", "third")
    scenes = [RadioScene(truth.single_victim(i)) for i in range(3)]
    uav, port = f"t{uuid.uuid4().hex[:6]}", free_port()
    drone = Drone(port, uav)
    proc = serve(tmp_path, write(tmp_path, mission), uav, port, *flags)
    try:
        assert drone.alive.wait(60), proc.text()
        steps, across, prev = [], 0, (0.0, 0.0, 0.0)
        for seq in range(1, 61):
            x, y, hd = 3.0 + 0.1 * seq, 3.0 + 0.05 * seq, 7.0 * seq
            got = drone.pose(seq, x, y, hd, answers=3)
            steps.append(got)
            assert [g["tx_id"] for g in got] == ["aa:bb", "second", "third"]
            assert {g["t"] for g in got} == {seq * 0.05}
            assert [g["seq"] for g in got] == [3 * seq - 2, 3 * seq - 1, 3 * seq]
            assert [g["frequency_hz"] for g in got] == [2.4e9, 2.4e9, 2.412e9]
            for k, g in enumerate(got):
                assert set(g) == TODAY_KEYS | {"tx_id", "frames_sent", "frames_lost"}
                assert RssSample.from_json(json.dumps(g)).tx_id == g["tx_id"]
                assert 0 <= g["frames_lost"] <= g["frames_sent"]
                # Heard, unless every frame that ended was lost (the room is loud enough
                # that none is below the sensitivity).
                assert (g["rss_dbm"] is None) == (g["frames_sent"] == g["frames_lost"])
                # No fading, no noise: the mean at the pose of the step the frame started
                # in (this one, or the one before for a frame on air across the pose).
                here = float(scenes[k].rss_dbm([[x, y, 1.5]], [hd])[0])
                if g["rss_dbm"] is not None and g["rss_dbm"] != pytest.approx(here, abs=1e-9):
                    px, py, phd = prev
                    before = float(scenes[k].rss_dbm([[px, py, 1.5]], [phd])[0])
                    assert g["rss_dbm"] == pytest.approx(before, abs=1e-9)
                    across += 1
            prev = (x, y, hd)
        sent = [sum(s[k]["frames_sent"] for s in steps) for k in range(3)]
        lost = [sum(s[k]["frames_lost"] for s in steps) for k in range(3)]
        assert all(60 <= n <= 190 for n in sent), sent   # 40 frames/s over 3 s of sim time
        assert lost[2] == 0                               # alone on its channel
        assert sum(s[0]["rss_dbm"] is not None for s in steps) > 30
        assert across < 10   # 1.3 ms frames across 50 ms steps: a few
        assert proc.proc.poll() is None
    finally:
        proc.stop()
        drone.close()
    assert "frames of aa:bb:" in proc.text() and "lost to collisions" in proc.text()


def test_one_victim_without_id_keeps_todays_payload(tmp_path: Path) -> None:
    uav, port = f"t{uuid.uuid4().hex[:6]}", free_port()
    drone = Drone(port, uav)
    proc = serve(tmp_path, write(tmp_path, small_mission()), uav, port, "--victim", "13,10")
    try:
        assert drone.alive.wait(60), proc.text()
        scene = RadioScene(small_mission().with_victim((13.0, 10.0)))
        for seq in range(1, 4):
            (got,) = drone.pose(seq, 4.0, 5.0, 90.0, answers=1)
            assert set(got) == TODAY_KEYS    # no tx_id, no frame counters: a reading per pose
            assert got["rss_dbm"] == pytest.approx(float(scene.rss_dbm([[4, 5, 1.5]], [90])[0]),
                                                   abs=1e-9)
    finally:
        proc.stop()
        drone.close()


@pytest.mark.parametrize(("flags", "needle"), [
    (["--victim", "-5,5"], "--victim -5,5: outside the plan"),
    (["--victim", "3,3", "--victim", "-5,5"], "--victim -5,5: outside the plan"),
    (["--victim", "a@3,3", "--victim", "a@4,4"], "--victim a@4,4: duplicate id"),
])
def test_serve_refuses_bad_victims_with_exit_2(tmp_path: Path, flags: list[str],
                                                needle: str) -> None:
    out = subprocess.run([PY, "-m", "rf_world.cli", "serve",
                          str(write(tmp_path, small_mission())), *flags],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert needle in out.stdout and "Traceback" not in out.stdout + out.stderr


def test_a_mission_victim_without_position_needs_a_flag(tmp_path: Path) -> None:
    data = json.loads(small_mission().with_changes(victims=(
        {"id": "a", "position": (14.0, 11.0)}, {"id": "b"})).canonical_json())
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    assert load_mission(path).victims[1].position is None
    out = subprocess.run([PY, "-m", "rf_world.serve", str(path)], capture_output=True,
                         text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2 and "victims[1] (b)" in out.stdout, out.stdout
