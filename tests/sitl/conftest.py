"""Fixtures of the real-SITL tests: the binary (or a clean skip) and the two-room plan."""

from __future__ import annotations

from pathlib import Path

import pytest
from sitl_support import sitl_binary, write_plan


@pytest.fixture(scope="session")
def sitl_path() -> Path:
    """The ArduCopter SITL binary; the test is skipped when none is installed."""
    path = sitl_binary()
    if path is None:
        pytest.skip("no ArduCopter SITL: set SAR_ARDUPILOT_SITL or put it at "
                    "../shared/sitl/arducopter")
    return path


@pytest.fixture(scope="module")
def plan_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_plan(tmp_path_factory.mktemp("plan"))
