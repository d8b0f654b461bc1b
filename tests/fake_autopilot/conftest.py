"""Fixtures of the fake_autopilot tests: a real `fake-autopilot` subprocess per test."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fa_support import MISSION1, Running, start_autopilot


@pytest.fixture
def autopilot(tmp_path: Path) -> Iterator[Any]:
    """`autopilot(mission, *args)` starts one; all are stopped at teardown."""
    started: list[Running] = []

    def _start(mission: Path = MISSION1, *args: str) -> Running:
        r = start_autopilot(mission, *args, tlog=tmp_path / f"run{len(started)}.tlog")
        started.append(r)
        return r

    yield _start
    for r in started:
        r.stop()
