"""Fixtures of the rf_world tests."""

from __future__ import annotations

import pytest
from rf_support import MISSIONS, PAPER_PLANS

from rf_world.mission import Mission, load_mission


@pytest.fixture(scope="session", params=PAPER_PLANS)
def paper_mission(request: pytest.FixtureRequest) -> Mission:
    return load_mission(MISSIONS / f"{request.param}.yaml")
