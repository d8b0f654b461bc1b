"""Flight-mode numbers of PX4 and ArduCopter (HEARTBEAT `custom_mode`), and their encodings.

PX4: `custom_mode = main << 16 | sub << 24`; DO_SET_MODE carries `main` in param2 and `sub` in
param3. ArduCopter: `custom_mode` is the Copter mode number, carried in DO_SET_MODE param2.
Position control by a companion computer is PX4 OFFBOARD and ArduCopter GUIDED (MAVSDK maps its
offboard mode to GUIDED on ArduPilot).
"""

from __future__ import annotations

from enum import IntEnum

from sar_common.mav.ids import MavAutopilot

__all__ = [
    "CopterMode",
    "Px4Mode",
    "custom_mode_of_command",
    "position_control_mode",
    "px4_custom_mode",
    "px4_main_sub",
]


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's `custom_mode` of a main mode and (for AUTO) a sub mode."""
    return main << 16 | sub << 24


def px4_main_sub(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 `custom_mode`: what DO_SET_MODE param2 and param3 carry."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


class Px4Mode(IntEnum):
    """PX4 main modes and AUTO sub modes, as `custom_mode`."""

    MANUAL = px4_custom_mode(1)
    ALTCTL = px4_custom_mode(2)
    POSCTL = px4_custom_mode(3)
    AUTO_READY = px4_custom_mode(4, 1)
    AUTO_TAKEOFF = px4_custom_mode(4, 2)
    AUTO_LOITER = px4_custom_mode(4, 3)     # "Hold"
    AUTO_MISSION = px4_custom_mode(4, 4)
    AUTO_RTL = px4_custom_mode(4, 5)
    AUTO_LAND = px4_custom_mode(4, 6)
    ACRO = px4_custom_mode(5)
    OFFBOARD = px4_custom_mode(6)
    STABILIZED = px4_custom_mode(7)


class CopterMode(IntEnum):
    """ArduCopter mode numbers (the subset a multicopter without RC can sensibly be put into)."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    CIRCLE = 7
    LAND = 9
    DRIFT = 11
    SPORT = 13
    POSHOLD = 16
    BRAKE = 17
    SMART_RTL = 21


_POSITION_CONTROL: dict[int, int] = {MavAutopilot.PX4: int(Px4Mode.OFFBOARD),
                                     MavAutopilot.ARDUPILOTMEGA: int(CopterMode.GUIDED)}


def position_control_mode(autopilot: int | None) -> int | None:
    """The `custom_mode` in which `autopilot` follows a companion's setpoints (None: unknown)."""
    return _POSITION_CONTROL.get(autopilot) if autopilot is not None else None


def custom_mode_of_command(autopilot: int, param2: float, param3: float) -> int:
    """The `custom_mode` a DO_SET_MODE asks for (PX4: main and sub; ArduPilot: the number)."""
    if autopilot == MavAutopilot.PX4:
        return px4_custom_mode(int(param2), int(param3))
    return int(param2)
