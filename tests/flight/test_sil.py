"""`companion sil`: the whole stack in one command, its summary, and nothing left behind."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
from pathlib import Path

from flight_support import FP1, FP2, read_flight_log
from testkit import REPO, console_script, wait_until

from companion.sil import policy_for
from rf_world.mission import load_mission

SIL = [console_script("companion"), "sil"]


def processes_mentioning(text: str) -> list[str]:
    """Command lines of live processes that mention `text` (our run directory)."""
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmd:
            out.append(f"{pid}: {cmd}")
    return out


def test_sil_flies_and_cleans_up(tmp_path: Path, policies: dict[str, Path]) -> None:
    out = tmp_path / "runs"
    uav = f"sil{os.getpid()}"
    res = subprocess.run([*SIL, str(FP2), "--policy", str(policies["floorplan2"]),
                          "--speed", "20", "--personality", "ardupilot", "--backend",
                          "pymavlink", "--json", str(tmp_path / "sil.json"), "--out", str(out),
                          "--uav", uav],
                         capture_output=True, text=True, cwd=REPO, timeout=180)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert "victim_found" in res.stdout, res.stdout
    assert re.search(r"wall penetrations +0 ", res.stdout), res.stdout
    figures = json.loads((tmp_path / "sil.json").read_text())
    assert figures["summary"]["success_rate"] == 1.0
    assert figures["summary"]["wall_penetrations"] == 0
    assert abs(figures["summary"]["spl"] - 1.0) < 1e-9
    start = figures["per_start"][0]
    assert start["estimate_error_m"] <= load_mission(FP2).search.found_radius_m
    run_dir = Path(figures["run_dir"])
    for name in ("companion.log", "rf-world.log", "autopilot.log", "autopilot.tlog",
                 "mosquitto.log"):
        assert (run_dir / name).exists(), name
    assert list(run_dir.glob("*/trajectory.png"))
    wait_until(lambda: not processes_mentioning(str(out)) and not processes_mentioning(uav), 10,
               "no process left")


def searching(out: Path) -> bool:
    """Has the companion of a sil run under `out` recorded the start of its search?"""
    return any(r["kind"] == "status" and r["state"] == "searching"
               for log in out.glob("*/*/flight.jsonl") for r in read_flight_log(log))


def _default_sigint() -> None:
    """Ctrl-C as at a terminal: a shell without job control starts background commands (a CI
    runner's, say) with SIGINT ignored, and the child would inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sil_ctrl_c_leaves_nothing(tmp_path: Path, policies: dict[str, Path]) -> None:
    out = tmp_path / "runs"
    uav = f"ctrlc{os.getpid()}"  # on every child's command line (rf-world's too)
    console = tmp_path / "sil-console.txt"
    with open(console, "wb") as fh:
        proc = subprocess.Popen([*SIL, str(FP2), "--policy", str(policies["floorplan2"]),
                                 "--speed", "5", "--out", str(out), "--uav", uav], cwd=REPO,
                                stdout=fh, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=_default_sigint)
    try:
        # A real deadline, however quiet the process is meanwhile.
        wait_until(lambda: searching(out) or proc.poll() is not None, 90,
                   "the companion's flight log to record the search", poll_s=0.05)
        assert proc.poll() is None, console.read_text()[-3000:]
        # sil itself, rf-world, the autopilot and companion fly name the drone; mosquitto's
        # configuration is in the run directory.
        assert len(processes_mentioning(uav)) >= 4
        assert len(processes_mentioning(str(out))) >= 3
        proc.send_signal(signal.SIGINT)  # what Ctrl-C sends to the foreground process
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 1
    assert "interrupted" in console.read_text()
    wait_until(lambda: not processes_mentioning(str(out)) and not processes_mentioning(uav), 10,
               "no process left after Ctrl-C")


def test_sil_refuses_a_policy_for_another_mission(tmp_path: Path,
                                                   policies: dict[str, Path]) -> None:
    res = subprocess.run([*SIL, str(FP2), "--policy", str(policies["floorplan1"]),
                          "--out", str(tmp_path)], capture_output=True, text=True, cwd=REPO,
                         timeout=60)
    assert res.returncode == 2
    assert "mission sha256" in res.stderr and "floorplan1" in res.stderr
    assert not list(tmp_path.iterdir())  # nothing was started


def test_policy_is_trained_once_and_cached(tmp_path: Path) -> None:
    said: list[str] = []
    mission = load_mission(FP1)
    first = policy_for(mission, None, tmp_path, said.append)
    second = policy_for(mission, None, tmp_path, said.append)
    assert first == second and first.is_file()
    assert any("training a policy" in s for s in said)
    assert "cached" in said[-1]
