"""Fixtures of the real-SITL tests: the binary (or a clean skip), the two-room plan, and one
SITL booted for the whole session (its EKF takes about 40 s of its own time)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from sitl_support import START, sitl_binary, write_plan

from companion.sil.ardupilot import ArduPilotSitl, SitlBinary, SitlTelemetry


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


@pytest.fixture(scope="session")
def real_sitl(sitl_path: Path, tmp_path_factory: pytest.TempPathFactory
              ) -> Iterator[tuple[ArduPilotSitl, SitlTelemetry]]:
    """A SITL started at the plan's start, and our telemetry client on its SERIAL0 (not
    waited for: `telemetry.ready` says when the EKF gives a position). The flight test asks
    for it too, so that this boot overlaps that flight instead of adding to it."""
    tmp = tmp_path_factory.mktemp("sitl")
    # At --speedup 3, as the fake it is compared with runs at --speed 3: every answer is on the
    # SITL's own clock (ACKs, modes, states, arrival within tolerances), none on wall time.
    sitl = ArduPilotSitl(SitlBinary.resolve(sitl_path, None), log_path=tmp / "sitl.log",
                         speedup=3)
    child = sitl.start()
    telemetry = SitlTelemetry(sitl.ports.serial0, origin_xy=START, tlog=tmp / "sitl.tlog")
    try:
        telemetry.start(alive=child.alive)
        yield sitl, telemetry
    finally:
        telemetry.stop()
        sitl.stop()
