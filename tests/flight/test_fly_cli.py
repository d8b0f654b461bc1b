"""`companion fly` at its edges: no rf_world, bad input refused clearly, unreachable link."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
from flight_support import FLY_NO_RF_WORLD, FP2, read_flight_log
from testkit import PY, REPO, free_port


def fly(*args: str, timeout_s: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*FLY_NO_RF_WORLD, *args], capture_output=True, text=True,
                          cwd=REPO, timeout=timeout_s)


def test_flight_path_imports_nothing_from_rf_world() -> None:
    code = (
        "import sys\n"
        "from companion.cli import main\n"
        "try:\n"
        "    main(['fly', '--help'])\n"
        "except SystemExit as e:\n"
        "    assert e.code == 0, e.code\n"
        "import companion.flight.cli, companion.flight.runner, companion.flight.plot\n"
        "import companion.flight.link_mavsdk, companion.flight.link_pymavlink\n"
        "bad = sorted(m for m in sys.modules if m == 'rf_world' or m.startswith('rf_world.'))\n"
        "assert not bad, bad\n"
        "print('clean')\n")
    out = subprocess.run([PY, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("clean")


def test_policy_for_another_mission_is_refused(policies: dict[str, Path]) -> None:
    out = fly("--policy", str(policies["floorplan1"]), "--mission", str(FP2))
    assert out.returncode == 2
    assert "policy was trained for something else" in out.stderr
    assert "floorplan1" in out.stderr and "floorplan2" in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize(("args", "needle"), [
    (("--link", "tcp://nowhere"), "--link"),
    (("--link", "udpin://0.0.0.0:99999"), "out of range"),
    (("--mqtt", "http://broker"), "--mqtt"),
    (("--max-steps", "0"), "--max-steps"),
    (("--backend", "ros"), "invalid choice"),
])
def test_bad_flags_are_exit_2(policies: dict[str, Path], args: tuple[str, ...],
                              needle: str) -> None:
    out = fly("--policy", str(policies["floorplan2"]), "--mission", str(FP2), *args)
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr


def test_bad_files_are_exit_2(tmp_path: Path, policies: dict[str, Path]) -> None:
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    out = fly("--policy", str(junk))
    assert out.returncode == 2 and "junk.npz" in out.stderr
    out = fly("--policy", str(tmp_path / "missing.npz"))
    assert out.returncode == 2 and "no such policy file" in out.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nuav: {start: [1]}\nfloorplan: {size_m: [10, 10]}\n")
    out = fly("--policy", str(policies["floorplan2"]), "--mission", str(bad))
    assert out.returncode == 2 and "bad.yaml: uav.start" in out.stderr


@pytest.mark.parametrize("backend", ["mavsdk", "pymavlink"])
def test_unreachable_link_is_a_clear_failure(tmp_path: Path, policies: dict[str, Path],
                                             backend: str) -> None:
    """Nobody on the MAVLink port, no broker: the connect step fails, exit 1, no traceback, and
    the failsafe event waits in the flight log. With -v: DEBUG for our loggers, not for the
    libraries (matplotlib draws the trajectory at the end and would flood the log)."""
    out = fly("--policy", str(policies["floorplan2"]), "--mission", str(FP2), "--backend",
              backend, "--link", f"udpin://127.0.0.1:{free_port()}", "--connect-timeout-s",
              "1.5", "--mqtt", f"mqtt://127.0.0.1:{free_port()}", "--out", str(tmp_path),
              "--json", str(tmp_path / "flight.json"), "-v")
    assert out.returncode == 1, out.stderr
    text = out.stdout + out.stderr
    assert "Traceback" not in text
    summary = json.loads((tmp_path / "flight.json").read_text())
    assert summary["outcome"] == "failed" and summary["steps"] == 0
    assert summary["reason"].startswith("connect: timed out after 1.5 s waiting for an "
                                        "autopilot heartbeat"), summary["reason"]
    # The broker was never there: the event is undelivered, kept in the flight log.
    assert summary["events_undelivered"] == 1
    (log,) = tmp_path.glob("*/flight.jsonl")
    events = [r for r in read_flight_log(log) if r["kind"] == "event"]
    assert [(e["event"], e["reason"]) for e in events] == [("failsafe", "link_error")]
    assert Path(summary["plot"]).is_file()  # matplotlib did run
    debug = [line for line in text.splitlines() if re.search(r" companion DEBUG ", line)]
    assert any("flight options: FlightOptions(" in line for line in debug), text[-2000:]
    noisy = [line for line in debug if re.search(r"findfont|matplotlib|selector|font", line)]
    assert not noisy, noisy[:5]
