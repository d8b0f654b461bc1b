"""The ground page in a real browser during a real `companion sil --ground` flight.

Playwright (PyPI) drives Debian's chromium headless (`executable_path`: Playwright's own
browser download is out of reach here; `.ci/run` installs `chromium`). The flight is the
belief oracle (tests/flight/oracle_searcher.py: a short path to a known cell, with a belief to
show) hovering after its find, so that the operator's land button is what ends it. The page
must load, the drone's marker move, the victim found appear, and the land button land the
drone. The screenshot is saved with the run's outputs.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from flight_support import FP2, read_flight_log
from testkit import REPO, console_script, free_port, wait_until

sync_api = pytest.importorskip("playwright.sync_api")

HERE = Path(__file__).resolve().parent
CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"),
                             "/usr/bin/chromium") if p and Path(p).exists()), None)
TARGET = (14.0, 9.0)
"""Nine moves from floorplan2's take-off point (5, 5), inside the start office."""

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed "
                                                         "(apt-get install chromium)")


def _page_up(port: int) -> bool:
    import urllib.error
    import urllib.request
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=1) as r:
            return bool(json.loads(r.read())["broker"]["connected"])
    except (OSError, urllib.error.URLError, ValueError):
        return False


def test_ground_page_follows_a_sil_flight(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    uav = f"gb{os.getpid()}"
    port = free_port()
    env = {**os.environ,
           "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "ORACLE_VICTIM": f"{TARGET[0]:g},{TARGET[1]:g}"}
    console = tmp_path / "sil-console.txt"
    with open(console, "wb") as fh:
        sil = subprocess.Popen(
            [console_script("companion"), "sil", str(FP2), "--searcher",
             "oracle_searcher:make_with_belief", "--victim", f"{TARGET[0]:g},{TARGET[1]:g}",
             "--speed", "10", "--uav", uav, "--out", str(out), "--ground", f"127.0.0.1:{port}",
             "--fly-arg=--on-found=hover", "--fly-arg=--hover-s=120"],
            stdout=fh, stderr=subprocess.STDOUT, cwd=REPO, env=env)
    try:
        wait_until(lambda: _page_up(port) or sil.poll() is not None, 90, "the ground page")
        assert sil.poll() is None, console.read_text()[-3000:]
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                         args=["--no-sandbox", "--disable-gpu"])
            try:
                page = browser.new_page(viewport={"width": 1400, "height": 860})
                page.goto(f"http://127.0.0.1:{port}/")
                sync_api.expect(page.get_by_test_id("mission")).to_have_text("floorplan2")
                marker = page.get_by_test_id(f"uav-{uav}")
                sync_api.expect(marker).to_have_attribute("data-x", _a_number(), timeout=90_000)
                x0 = float(marker.get_attribute("data-x") or "nan")
                y0 = float(marker.get_attribute("data-y") or "nan")
                # The marker moves with the drone (telemetry at 1 Hz).
                page.wait_for_function(
                    """([id, x0, y0]) => {
                         const el = document.querySelector(`[data-testid="uav-${id}"]`);
                         return el && Math.hypot(el.dataset.x - x0, el.dataset.y - y0) > 0.9;
                       }""", arg=[uav, x0, y0], timeout=90_000)
                # The victim found appears, where the drone declared it.
                victim = page.locator('[data-testid^="victim-"]')
                sync_api.expect(victim).to_have_count(1, timeout=90_000)
                vx = float(victim.get_attribute("data-x") or "nan")
                vy = float(victim.get_attribute("data-y") or "nan")
                assert math.dist((vx, vy), TARGET) < 0.5, (vx, vy)
                assert victim.get_attribute("data-uav") == uav
                sync_api.expect(page.get_by_test_id(f"target-{uav}")).to_be_attached()
                sync_api.expect(page.get_by_test_id(f"belief-{uav}")).to_have_count(1)
                for cmd in ("land", "rtl", "abort"):
                    sync_api.expect(page.get_by_test_id(f"cmd-{cmd}-{uav}")).to_be_visible()
                    sync_api.expect(page.get_by_test_id(f"cmd-{cmd}-all")).to_be_visible()
                run_dir = next(out.glob("*"))
                page.screenshot(path=str(run_dir / "ground.png"))
                # The land button ends the hover: the drone lands, the page shows it.
                page.get_by_test_id(f"cmd-land-{uav}").click()
                sync_api.expect(page.get_by_test_id("cmd-result")).to_contain_text(
                    f"land sent to sar/{uav}/cmd")
                sync_api.expect(page.get_by_test_id(f"state-{uav}")).to_have_text(
                    "landed", timeout=60_000)
            finally:
                browser.close()
        code = sil.wait(60)
    finally:
        if sil.poll() is None:
            sil.terminate()
            sil.wait(30)
    text = console.read_text()
    assert code == 0, text[-3000:]
    log = read_flight_log(next(out.glob("*/*/flight.jsonl")))
    events = [r for r in log if r["kind"] == "event"]
    assert [e["event"] for e in events][-2:] == ["victim_found", "operator"]
    assert events[-1]["command"] == "land" and events[-1]["during"] == "hover"
    assert log[-1]["kind"] == "end" and log[-1]["outcome"] == "found"
    states = [r["state"] for r in log if r["kind"] == "status"]
    assert states[-1] == "landed"
    assert (run_dir / "ground.png").stat().st_size > 10_000


def _a_number() -> object:
    import re
    return re.compile(r"^-?\d+(\.\d+)?$")
