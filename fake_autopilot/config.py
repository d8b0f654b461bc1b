"""Run configuration of the fake autopilot: parsed at the edge, frozen inside."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from fake_autopilot.errors import ConfigError, LinkUrlError
from fake_autopilot.faults import Faults
from sar_common.mav import links
from sar_common.mav.links import LinkUrl
from sar_common.mav.signing import SigningKey
from sar_common.sim import speed_problem

__all__ = ["DEFAULT_LINKS", "AutopilotConfig", "LinkUrl", "parse_link_url"]

Personality = Literal["px4", "ardupilot"]
LossAction = Literal["land", "rtl", "hold", "off"]

# PX4 SITL: from 14580 to 14540 (offboard API) and from 18570 to 14550 (ground station).
DEFAULT_LINKS: tuple[str, ...] = ("udpout://127.0.0.1:14540", "udpout://127.0.0.1:14550")


def parse_link_url(url: str) -> LinkUrl:
    """A `--link` URL (`sar_common.mav.links` forms: udpin, udpout, tcpin, tcp; IP addresses
    or host names, looked up by the server when the link opens and while not found)."""
    try:
        return LinkUrl.parse(url)
    except links.LinkUrlError as exc:
        raise LinkUrlError(exc.url, exc.problem) from exc


@dataclass(frozen=True)
class AutopilotConfig:
    """Everything a run needs besides the mission (units in the names)."""

    personality: Personality = "px4"
    """Which real autopilot to behave like toward clients."""
    speed: float = 1.0
    """Simulated time runs this many times faster than wall-clock time."""
    links: tuple[LinkUrl, ...] = field(
        default_factory=lambda: tuple(parse_link_url(u) for u in DEFAULT_LINKS))
    """MAVLink links served at once."""
    uav: str = "uav1"
    """The `<uav>` part of the Zenoh keys."""
    zenoh: bool = True
    """Publish the ground-truth pose and the liveliness token on Zenoh."""
    zenoh_connect: tuple[str, ...] = ()
    zenoh_listen: tuple[str, ...] = ()
    zenoh_config_file: Path | None = None
    """Zenoh's own configuration file to start from (TLS, user/password)."""
    tlog: Path | None = None
    """Where to record every frame sent and received (None: no tlog)."""
    home_lat_deg: float | None = None
    """Latitude of the local NED origin (the take-off point); None: the personality's default."""
    home_lon_deg: float | None = None
    home_alt_m: float | None = None
    """AMSL altitude of the floor at the take-off point (m)."""
    slow_ekf: bool = False
    """ArduPilot only: replay the recorded slow start (boot 2 s, origin at 20 s, position
    estimate at 41.6 s, sim time), refusing to arm in GUIDED until then."""
    ardupilot_streams: bool = False
    """ArduPilot only: stream telemetry unprompted like PX4 (the real one waits for
    SET_MESSAGE_INTERVAL)."""
    offboard_warmup_s: float = 0.0
    """PX4: 0 (PX4's code): a setpoint within COM_OF_LOSS_T is enough for OFFBOARD; > 0: the
    setpoints must also have streamed at > 2 Hz this long (wall s) first."""
    offboard_loss_land_s: float = 5.0
    """PX4: wall seconds in the offboard-loss hold before the vehicle lands (the hold itself
    starts after COM_OF_LOSS_T, a parameter, without setpoints)."""
    companion_timeout_s: float = 3.0
    """Wall seconds without a companion heartbeat (sysid 1, compid != 1) before the failsafe."""
    companion_loss_action: LossAction = "land"
    """What the companion heartbeat-loss failsafe does while flying."""
    battery_endurance_s: float = 1200.0
    """Sim seconds from full to empty while armed (hover and cruise alike)."""
    battery_start_pct: float = 100.0
    max_speed_mps: float | None = None
    """Horizontal speed limit (m/s); None: the mission's `uav.speed_mps`."""
    physics_rate_hz: float = 100.0
    """Physics steps per simulated second."""
    signing_key: SigningKey | None = None
    """MAVLink 2 signing: sign every frame sent and refuse every frame received that is
    unsigned, wrongly signed or replayed (None: no signing, as the real SITLs by default)."""
    faults: Faults = field(default_factory=Faults)
    """Fault injection for tests (`faults.Faults`; none by default)."""
    odometry_drift_pct: float = 0.0
    """The position estimate (LOCAL_POSITION_NED, and setpoints read in its frame) drifts by
    this percentage of the distance flown (`sar_common.odometry`); walls and the Zenoh pose
    keep the truth. 0: the estimate is the truth."""
    yaw_drift_deg_per_min: float = 0.0
    """The yaw estimate (ATTITUDE) drifts at this rate, and turns the odometry with it."""
    odometry_seed: int = 0
    """Seed of the drift's random walk."""

    def __post_init__(self) -> None:
        problem = speed_problem(self.speed)
        if problem is not None:
            raise ConfigError("--speed", self.speed, problem)
        if not self.links:
            raise ConfigError("--link", (), "at least one link is needed")
        if self.max_speed_mps is not None and not 0 < self.max_speed_mps <= 50:
            raise ConfigError("--max-speed", self.max_speed_mps, "must be in (0, 50] m/s")
        if not 0 < self.battery_start_pct <= 100:
            raise ConfigError("--battery-start", self.battery_start_pct, "must be in (0, 100]")
        if not self.battery_endurance_s > 0:
            raise ConfigError("--battery-endurance", self.battery_endurance_s, "must be > 0")
        for name in ("offboard_warmup_s", "offboard_loss_land_s", "companion_timeout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError("--" + name.replace("_", "-"), value, "must be >= 0")
        if not 10 <= self.physics_rate_hz <= 1000:
            raise ConfigError("--physics-rate", self.physics_rate_hz, "must be in [10, 1000] Hz")
        if not (math.isfinite(self.odometry_drift_pct) and 0 <= self.odometry_drift_pct <= 100):
            raise ConfigError("--odometry-drift", self.odometry_drift_pct,
                              "must be a percentage in [0, 100]")
        if not (math.isfinite(self.yaw_drift_deg_per_min)
                and abs(self.yaw_drift_deg_per_min) <= 360):
            raise ConfigError("--yaw-drift", self.yaw_drift_deg_per_min,
                              "must be in [-360, 360] deg/min")
        if self.home_lat_deg is not None and not -90 <= self.home_lat_deg <= 90:
            raise ConfigError("--home-lat", self.home_lat_deg, "must be in [-90, 90]")
        if self.home_lon_deg is not None and not -180 <= self.home_lon_deg <= 180:
            raise ConfigError("--home-lon", self.home_lon_deg, "must be in [-180, 180]")
