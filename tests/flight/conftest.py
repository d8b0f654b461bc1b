"""Fixtures of the flight tests: trained policies and the path `companion eval` predicts."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from flight_support import FP1, FP2
from testkit import REPO, console_script

from companion.policy import save_policy
from companion.training.config import TrainConfig
from companion.training.trainer import train
from rf_world.mission import load_mission


def _policy(mission_path: Path, out: Path) -> Path:
    mission = load_mission(mission_path)
    save_policy(out, train(TrainConfig.from_mission(mission), mission).policy)
    return out


@pytest.fixture(scope="session")
def policies(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("policies")
    return {"floorplan2": _policy(FP2, d / "fp2.npz"), "floorplan1": _policy(FP1, d / "fp1.npz")}


@pytest.fixture(scope="session")
def predicted_fp2(policies: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
                  ) -> dict[str, object]:
    """`companion eval` on floorplan2 from the mission start: the predicted flight."""
    out = tmp_path_factory.mktemp("eval") / "eval.json"
    subprocess.run([console_script("companion"), "eval", str(FP2), "--policy",
                    str(policies["floorplan2"]), "--json", str(out), "--no-baselines"],
                   check=True, capture_output=True, cwd=REPO, timeout=300)
    start = json.loads(out.read_text())["per_start"][0]
    assert start["outcome"] == "found"
    return start
