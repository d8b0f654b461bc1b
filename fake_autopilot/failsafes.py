"""Failsafes: offboard setpoint loss (PX4), companion heartbeat loss, low battery.

Link failsafes run on wall-clock seconds (docs/DESIGN.md section 6), the battery on simulated
time. Each rule reads the vehicle, and when it fires says so in a STATUSTEXT and changes the mode.
"""

from __future__ import annotations

from fake_autopilot.config import AutopilotConfig
from fake_autopilot.personality import Behaviour
from fake_autopilot.protocol import Severity
from fake_autopilot.vehicle import Vehicle

__all__ = ["check_battery", "check_links", "companion_heartbeat"]

_LOSS_ACTIONS = {"land": Behaviour.LAND, "rtl": Behaviour.RTL, "hold": Behaviour.HOLD}


def companion_heartbeat(v: Vehicle) -> None:
    """A heartbeat from the companion (sysid 1, compid != 1) arrived at `v.now_wall`."""
    v.companion_hb_wall = v.now_wall
    if v.companion_failsafe:
        v.companion_failsafe = False
        v.out.text(Severity.INFO, "Companion heartbeat regained")


def check_links(v: Vehicle, cfg: AutopilotConfig) -> None:
    """PX4 OFFBOARD without setpoints for COM_OF_LOSS_T: Hold, then Land after
    `offboard_loss_land_s` more; the companion silent for `companion_timeout_s` while flying:
    `companion_loss_action`."""
    now = v.now_wall
    silent = v.stream.silent_for(now)
    if (v.p.offboard and v.armed and v.flying and v.behaviour == Behaviour.POSITION
            and silent is not None and silent > v.params["COM_OF_LOSS_T"]):
        v.switch(Behaviour.HOLD)
        v.enter(Behaviour.HOLD)
        v.offboard_failsafe_since = now
        v.out.text(Severity.CRITICAL, "Failsafe: offboard setpoints lost, holding")
    if (v.offboard_failsafe_since is not None and v.behaviour == Behaviour.HOLD
            and now - v.offboard_failsafe_since > cfg.offboard_loss_land_s):
        v.offboard_failsafe_since = None
        if v.flying:
            v.out.text(Severity.CRITICAL, "Failsafe: offboard still lost, landing")
            v.mode_command(Behaviour.LAND)
    if (cfg.companion_loss_action != "off" and v.companion_hb_wall is not None
            and not v.companion_failsafe and v.armed and v.flying
            and now - v.companion_hb_wall > cfg.companion_timeout_s):
        v.companion_failsafe = True
        action = cfg.companion_loss_action
        v.out.text(Severity.CRITICAL, f"Failsafe: companion heartbeat lost, {action}")
        v.mode_command(_LOSS_ACTIONS[action])


def check_battery(v: Vehicle) -> None:
    """Below the personality's RTL level: return; below its LAND level: land (once each).
    Empty while flying: counted (`out_of_battery_in_air`, which must stay 0) and told."""
    if not v.flying:
        return
    if v.battery.fraction <= 0 and not v.battery_empty_in_air:
        v.battery_empty_in_air = True
        v.out_of_battery_in_air += 1
        v.out.text(Severity.EMERGENCY, "Battery empty in the air")
    rtl_at, land_at = v.p.battery.thresholds(v.params, v.battery)
    f = v.battery.fraction
    if f <= land_at and v.battery_stage < 2:
        v.battery_stage = 2
        v.out.text(Severity.CRITICAL, "Battery emergency: landing")
        v.mode_command(Behaviour.LAND)
    elif f <= rtl_at and v.battery_stage < 1:
        v.battery_stage = 1
        v.out.text(Severity.CRITICAL, "Battery low: returning")
        v.mode_command(Behaviour.RTL)
