"""Fixtures of the unknown-victim tests: the door plan, with the RSS map cache per session."""

from __future__ import annotations

from pathlib import Path

import pytest
from unknown_support import door_mission, write_plan

from rf_world.mission import Mission


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("maps")


@pytest.fixture
def door_file(tmp_path: Path, cache_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("SAR_CACHE_DIR", str(cache_dir))
    return write_plan(tmp_path)


@pytest.fixture
def door(tmp_path: Path, cache_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Mission:
    monkeypatch.setenv("SAR_CACHE_DIR", str(cache_dir))
    return door_mission(tmp_path)
