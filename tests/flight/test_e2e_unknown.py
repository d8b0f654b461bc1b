"""End to end with the victim unknown (issue 8, item 6): found where no training mission had one.

floorplan2's plan with the victim at (55, 38) in the north-east office (the mission's own victim
is at (38, 27)), shadowing 4 dB, Rician fading (K 6 dB) and 2 dB receiver noise. The flight's
mission file has no `victim.position`: only `rf-world serve --victim 55,38` knows the truth.
Every process is real and talks over loopback (Zenoh, MAVLink over UDP, MQTT); both backend x
personality pairs must find the victim (declared within `search.found_radius_m` of it, judged
on the truth) with 0 wall penetrations on the ground truth.

Cases per searcher: `q` (a policy trained here by `companion train MISSION --victims random`,
flown with `--policy g.npz`), `descent` and `sa_infotaxis` (`--searcher KIND`); each is
skipped, saying so, while its kind is not in `companion.search.factory.SEARCHER_KINDS`; plain
infotaxis, the baseline, is left to the benchmark (see METHODS). Run:

    PYTHONPATH=$PWD python -m pytest -q -rs tests/flight/test_e2e_unknown.py
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest
import yaml
from flight_support import FP2, FlightStack
from testkit import REPO, console_script

from companion.flight.flyer import build_searcher
from companion.search.factory import SEARCHER_KINDS
from companion.sil import wall_penetrations
from rf_world.mission import load_mission

VICTIM = (55.0, 38.0)
PAIRS = [("mavsdk", "px4"), ("pymavlink", "ardupilot")]
WORLD_SEED = 8
"""rf-world serve's seed: the shadowing field, fading and noise of this world (unseen in
training, which uses the mission's `radio.seed` or its own)."""


def unknown_noisy_mission(tmp: Path) -> Path:
    """floorplan2 without `victim.position`, with shadowing 4 dB, Rician fading, 2 dB noise,
    four samples per step and the default found rule (the paper's rule is kept for the
    reproduction only)."""
    data = yaml.safe_load(FP2.read_text())
    del data["victim"]["position"]
    data["search"].pop("found_rule", None)
    # The receiver averages four samples per step (in mW), as a real one would average over a
    # hover: the fading of one sample otherwise decides a declaration at the disc's edge.
    data["search"]["samples_per_step"] = 4
    data["radio"] = {**data.get("radio", {}), "shadowing": {"sigma_db": 4.0, "corr_m": 6.0},
                     "fading": "rician", "rician_k_db": 6.0, "noise_db": 2.0}
    out = tmp / "floorplan2-unknown-noisy.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _needs(kind: str) -> pytest.MarkDecorator:
    return pytest.mark.skipif(kind not in SEARCHER_KINDS,
                              reason=f"waits for the {kind!r} searcher in companion.search."
                                     f"factory.SEARCHER_KINDS (now {SEARCHER_KINDS})")


@pytest.fixture(scope="module")
def random_victims_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A policy trained over random victims on floorplan2's plan (`companion train ...
    --victims random`), never on the victim flown to here."""
    out = tmp_path_factory.mktemp("g") / "g.npz"
    res = subprocess.run([console_script("companion"), "train", str(FP2), "--victims", "random",
                          "--episodes", "3000", "--out", str(out)],
                         capture_output=True, text=True, cwd=REPO, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out


METHODS = [pytest.param("q", marks=_needs("q"), id="q"),
           pytest.param("descent", marks=_needs("descent"), id="descent"),
           pytest.param("sa_infotaxis", marks=_needs("sa_infotaxis"), id="sa_infotaxis"),
           # Plain infotaxis, the baseline, is measured by bench/bench_search.py (26 % on the
           # paper plans, noisy) and not flown here: on 2026-12-16 it made a false find 8.6 m
           # from this victim after 201 steps (mavsdk x px4) and flew 433 steps without a find
           # (pymavlink x ardupilot), each costing minutes of CI.
           ]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("backend", "personality"), PAIRS)
def test_e2e_unknown_victim(tmp_path: Path, request: pytest.FixtureRequest, method: str,
                            backend: str, personality: str) -> None:
    mission_path = unknown_noisy_mission(tmp_path)
    policy = None if method != "q" else request.getfixturevalue("random_victims_policy")
    fly_args = ("--searcher", method) if policy is None else ("--policy", str(policy))
    # Build (and cache) what the searcher needs of the plan here, so that a first-time plan
    # model is not counted in the flight's time.
    build_searcher(method, mission_path, policy=policy)
    with FlightStack(tmp_path, mission=mission_path, policy=None, personality=personality,
                     backend=backend, fly_args=fly_args,
                     rf_args=("--victim", f"{VICTIM[0]:g},{VICTIM[1]:g}",
                              "--seed", str(WORLD_SEED))) as stack:
        code, summary = stack.result(280)
        assert stack.fly is not None
        log = stack.fly.text()[-3000:]
        found = stack.wait_event("victim_found", 10) if code == 0 else None
        xy = stack.watcher.xy()
    mission = load_mission(mission_path)
    radius = mission.search.found_radius_m
    assert code == 0 and summary["outcome"] == "found", log
    assert summary["searcher"].startswith(method)  # infotaxis, q_<encoder>
    # Judged on the truth: declared within the found radius of the victim.
    assert math.dist(summary["estimate_xy"], VICTIM) <= radius, summary["estimate_xy"]
    assert found is not None
    assert math.dist((found["position"]["x"], found["position"]["y"]), VICTIM) <= radius
    # The flown path, in plan metres, from the take-off cell; no wall crossed.
    assert summary["path_xy"][0] == list(mission.uav.start)
    assert len(summary["path_xy"]) == summary["steps"] + 1
    assert len(xy) > 100
    assert wall_penetrations(mission, xy) == 0
    # A flight decision takes < 50 ms (the bar), measured per step in flight.
    assert summary["decide_ms"]["median"] < 50.0, summary["decide_ms"]
