"""Someone else flies the vehicle: a disarm, or a mode change the companion did not ask for.

Between the switch to position control (OFFBOARD / GUIDED) and the start of a finisher, the
companion alone changes the mode. `InterventionWatch` reads the autopilot's heartbeat: once it
has shown the vehicle armed in that mode, a heartbeat disarmed (`disarmed_by_other`) or in any
other mode (`mode_changed`: a ground station, an RC pilot, an autopilot failsafe) ends the
search under that name, never as a wall block. The pilot checks it on every position update,
the supervisor while the search waits for anything else.
"""

from __future__ import annotations

from typing import Literal

from companion.flight.link import Link
from sar_common.mav.modes import CopterMode, Px4Mode, position_control_mode

__all__ = ["RETURN_OR_LAND_MODES", "InterventionWatch", "OutsideIntervention"]

Reason = Literal["mode_changed", "disarmed_by_other"]

RETURN_OR_LAND_MODES = frozenset({int(Px4Mode.AUTO_RTL), int(Px4Mode.AUTO_LAND),
                                  int(CopterMode.RTL), int(CopterMode.LAND),
                                  int(CopterMode.SMART_RTL)})
"""custom_mode values (PX4 and ArduCopter) in which the autopilot brings the vehicle down by
itself; the two tables do not overlap (PX4 packs main and sub mode in the high bytes)."""


class OutsideIntervention(Exception):
    """The vehicle was disarmed, or its mode changed, by someone else. `reason` names it."""

    def __init__(self, reason: Reason, detail: str) -> None:
        self.reason = reason
        self.detail = detail
        super().__init__(f"{reason}: {detail}")


class InterventionWatch:
    """Watches the heartbeat for a disarm or a mode the companion did not ask for."""

    def __init__(self, link: Link) -> None:
        self._link = link
        self.active = False
        self._seen = False

    def expect_position_control(self) -> None:
        """The companion has asked for position control: watch from its first heartbeat."""
        self.active, self._seen = True, False

    def stop(self) -> None:
        """The companion changes the mode itself from now on (land, return), or the link is
        lost: stop watching."""
        self.active = False

    def check(self) -> OutsideIntervention | None:
        """The intervention the last heartbeat shows, None if none."""
        if not self.active:
            return None
        st = self._link.state
        want = position_control_mode(st.autopilot)
        if st.armed and want is not None and st.custom_mode == want:
            self._seen = True
            return None
        if not self._seen:
            return None  # the heartbeat has not shown position control yet
        if not st.armed:
            return OutsideIntervention("disarmed_by_other", "the heartbeat shows the vehicle "
                                                            "disarmed")
        return OutsideIntervention("mode_changed", f"custom_mode {st.custom_mode} instead of "
                                                   f"{want} (position control)")
