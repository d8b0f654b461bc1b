"""TCP MAVLink links and host names, both ends, on live flights (the real SITLs offer TCP:
ArduPilot's `tcp:127.0.0.1:5760`): the companion connecting to the autopilot's `tcpin://`
server (MAVSDK and pymavlink alike), and the autopilot connecting by host name to the
companion's `tcpin://` server."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import FP2
from flight_support import FlightStack
from testkit import free_port

pytestmark = pytest.mark.timeout(240)


@pytest.mark.parametrize(("personality", "backend", "ap_link", "fly_link"), [
    ("px4", "mavsdk", "tcpin://127.0.0.1:{port}", "tcp://127.0.0.1:{port}"),
    ("ardupilot", "pymavlink", "tcp:localhost:{port}", "tcpin://127.0.0.1:{port}"),
    ("px4", "pymavlink", "tcpin://0.0.0.0:{port}", "tcp:localhost:{port}"),
    ("ardupilot", "mavsdk", "tcp://127.0.0.1:{port}", "tcpin:127.0.0.1:{port}"),
])
def test_search_over_tcp(tmp_path: Path, policies: dict[str, Path], personality: str,
                         backend: str, ap_link: str, fly_link: str) -> None:
    port = free_port()
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality=personality, backend=backend,
                     ap_args=("--link", ap_link.format(port=port)),
                     fly_args=("--link", fly_link.format(port=port))) as stack:
        code, summary = stack.result(180)
        assert stack.fly is not None
        text = stack.fly.text()
    assert code == 0, text[-3000:]
    assert summary["outcome"] == "found"
