"""A lightweight MAVLink autopilot (PX4 or ArduPilot personality) with multirotor kinematics.

The physics and the vehicle state machine are pure (`physics`, `vehicle`, `flight`, with
`core` routing MAVLink to them); the MAVLink server, the links, the tlog and the Zenoh pose
publisher are a thin shell around them (`server`). pymavlink is used in exactly one module,
`mavlink_adapter`. The module map is in README.md.
"""

from fake_autopilot.config import AutopilotConfig, LinkUrl, parse_link_url
from fake_autopilot.errors import FakeAutopilotError, LinkUrlError

__all__ = [
    "AutopilotConfig",
    "FakeAutopilotError",
    "LinkUrl",
    "LinkUrlError",
    "parse_link_url",
]
