"""`companion sil missions/floorplan2.yaml --secure` finds the victim with both pairs, and
during the flight an anonymous `mosquitto_pub` to its broker is refused (issue 11's bar)."""

from __future__ import annotations

import http.cookiejar
import json
import shutil
import subprocess
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest
from flight_support import FP2, Proc
from testkit import console_script, free_port, wait_until

pytestmark = pytest.mark.timeout(300)
MOSQUITTO_PUB = shutil.which("mosquitto_pub")


def _http(port: int, path: str, opener: urllib.request.OpenerDirector | None = None,
          data: bytes | None = None) -> tuple[int, bytes]:
    try:
        with (opener or urllib.request.build_opener()).open(
                f"http://127.0.0.1:{port}{path}", data=data, timeout=5) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, b""
    except OSError:  # not up (yet)
        return 0, b""


def _logged_in_state(port: int, password_file: Path) -> bool:
    """Log in as the page's operator; True once the state says the broker is connected."""
    opener = urllib.request.build_opener(
        urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))
    form = urllib.parse.urlencode({"user": "operator",
                                   "password": password_file.read_text().strip()}).encode()
    if _http(port, "/login", opener, form)[0] != 200:  # 302 followed to the page
        return False
    code, body = _http(port, "/api/state", opener)
    return code == 200 and json.loads(body)["broker"]["connected"] is True


def first(pattern: str, root: Path) -> Path | None:
    found = sorted(root.glob(pattern))
    return found[0] if found else None


@pytest.mark.skipif(MOSQUITTO_PUB is None, reason="mosquitto_pub not installed "
                    "(Debian: mosquitto-clients)")
@pytest.mark.parametrize(("personality", "backend"), [("px4", "mavsdk"),
                                                      ("ardupilot", "pymavlink")])
def test_secure_sil_finds_the_victim_and_refuses_anonymous(
        tmp_path: Path, policies: dict[str, Path], personality: str, backend: str) -> None:
    assert MOSQUITTO_PUB is not None
    out = tmp_path / "runs"
    page = free_port()
    sil = Proc([console_script("companion"), "sil", str(FP2), "--secure", "--policy",
                str(policies["floorplan2"]), "--personality", personality, "--backend", backend,
                "--speed", "10", "--out", str(out), "--json", str(tmp_path / "sil.json"),
                "--ground", f"127.0.0.1:{page}"],
               tmp_path / "sil.log")
    try:
        wait_until(lambda: first("*/secure/ground.json", out) is not None, 60,
                   "the secured run's ground.json")
        wait_until(lambda: first("*/*/flight.jsonl", out) is not None
                   and '"kind": "step"' in (first("*/*/flight.jsonl", out) or Path()).read_text()
                   or sil.proc.poll() is not None, 90, "the first search step")
        ground = json.loads((first("*/secure/ground.json", out) or Path()).read_text())
        port = ground["mqtt"]["url"].rsplit(":", 1)[1]
        attempts = {
            "anonymous over TLS": [MOSQUITTO_PUB, "-h", "localhost", "-p", port, "--cafile",
                                   ground["mqtt"]["ca"], "-t", "sar/uav1/cmd", "-m", "abort",
                                   "-q", "1"],
            "anonymous, plain text": [MOSQUITTO_PUB, "-h", "localhost", "-p", port, "-t",
                                      "sar/uav1/cmd", "-m", "land", "-q", "1"],
        }
        results = {name: subprocess.run(cmd, capture_output=True, text=True, timeout=30)
                   for name, cmd in attempts.items()}
        # The ground page: closed without its login, open with it, over the ground's own
        # TLS connection to the broker.
        wait_until(lambda: _http(page, "/api/state")[0] != 0, 30, "the ground page")
        assert _http(page, "/api/state")[0] == 401
        wait_until(lambda: _logged_in_state(page, Path(ground["page"]["password_file"])),
                   30, "the secured ground page after the login")
        assert sil.proc.poll() is None, "the flight was over before the attempts"
        code = sil.wait(240)
    finally:
        sil.stop()
    for name, r in results.items():
        assert r.returncode != 0, (name, r.stdout, r.stderr)
    assert "not authori" in results["anonymous over TLS"].stderr.lower()
    assert code == 0, sil.text()[-3000:]
    summary = json.loads((tmp_path / "sil.json").read_text())
    run = summary["per_start"][0]
    assert run["outcome"] == "found" and run["failsafes"] == []
    assert summary["secure"]["mqtt"]["url"].startswith("mqtts://ground@")
