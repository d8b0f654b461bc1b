"""How a flight ends once the search is over: land, return to launch, or hover and then land;
and, whatever ended it, the vehicle landed and disarmed (`secure`).

Once a finisher has begun (`finishing`), the supervisor no longer interrupts: an operator
command goes to the hover, and a lost link shows as a landing that does not finish.
"""

from __future__ import annotations

import asyncio
import logging
import time

from companion.flight.intervention import RETURN_OR_LAND_MODES, InterventionWatch
from companion.flight.link import Link, LinkError
from companion.flight.mqtt import Command
from companion.flight.options import FlightOptions
from companion.flight.recorder import FlightRecorder

__all__ = ["Finishers"]


class Finishers:
    """Land, return or hover for one flight; `finishing` once any of them has begun."""

    def __init__(self, *, link: Link, recorder: FlightRecorder,
                 commands: asyncio.Queue[Command], options: FlightOptions,
                 logger: logging.Logger, watch: InterventionWatch | None = None) -> None:
        self._link = link
        self._watch = watch
        self._recorder = recorder
        self._commands = commands
        self._opt = options
        self._log = logger
        self.finishing = False
        self.landed = False
        """A landing or return this flight commanded has touched down."""
        self.secure_attempts = 0
        """Land and disarm commands `secure` sent."""
        self.land_refused = False
        """A landing this flight commanded was refused (then `secure` lands by the mode)."""

    def begin(self) -> None:
        """The search is over: from now on nothing interrupts the flight's end, and the
        companion changes the mode itself."""
        self.finishing = True
        if self._watch is not None:
            self._watch.stop()

    async def land(self) -> None:
        """Land where the vehicle is and wait until it is down."""
        self.begin()
        try:
            await self._link.land()
        except LinkError:
            self.land_refused = True
            raise
        self._recorder.record("land")
        await self._link.wait_landed(self._opt.land_timeout_s)
        self.landed = True
        self._recorder.set_state("landed")

    async def rtl(self) -> None:
        """Return to the take-off point, land there, wait until it is down."""
        self.begin()
        await self._link.return_to_launch()
        self._recorder.set_state("returning")
        await self._link.wait_landed(self._opt.land_timeout_s)
        self.landed = True
        self._recorder.set_state("landed")

    async def after_found(self) -> None:
        """The mission's `on_found`: land, rtl, or hover `hover_s` (an operator may land or
        rtl meanwhile), then land."""
        o = self._opt
        self.begin()
        if o.on_found == "hover":
            self._log.info("hovering %.0f s (an operator may land or rtl)", o.hover_s)
            self._recorder.record("hover", hover_s=o.hover_s)
            cmd: Command | None
            try:
                cmd = await asyncio.wait_for(self._commands.get(), o.hover_s)
            except TimeoutError:
                cmd = None
            if cmd is not None:  # the ground sees that its command ended the hover
                self._log.warning("operator %s during the hover", cmd)
                self._recorder.event("operator", command=cmd, during="hover")
            if cmd == "rtl":
                await self.rtl()
                return
            await self.land()
        elif o.on_found == "rtl":
            await self.rtl()
        else:
            await self.land()

    async def secure(self) -> str | None:
        """Land and disarm while the autopilot's heartbeats arrive: one command at a time
        (land while in the air, disarm once on the ground), each retried by the backend, at
        most `secure_attempts` of them within `secure_timeout_s`. None once the heartbeat
        shows the vehicle disarmed, else what stopped it."""
        o, link = self._opt, self._link
        self.begin()
        deadline = time.monotonic() + o.secure_timeout_s
        problem = "attempts spent"
        land_refused = self.land_refused
        while True:
            if not link.state.armed and link.heartbeat_age_s() < o.link_timeout_s:
                return None
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return f"not disarmed within {o.secure_timeout_s:g} s ({problem})"
            if link.heartbeat_age_s() >= o.link_timeout_s:
                try:
                    await link.wire.wait_for(lambda: link.heartbeat_age_s() < 1.0,
                                             min(remaining, o.link_timeout_s),
                                             "the autopilot's heartbeat")
                except TimeoutError:
                    return "no heartbeat from the autopilot"
                continue
            if self.secure_attempts >= o.secure_attempts:
                return f"{self.secure_attempts} commands sent, still armed ({problem})"
            self.secure_attempts += 1
            try:
                if link.on_ground():
                    await self._disarm(min(remaining, o.disarm_wait_s))
                elif self.secure_attempts == 1 and link.state.custom_mode in \
                        RETURN_OR_LAND_MODES:
                    # The autopilot is bringing it down by itself (a failsafe, a ground
                    # station): let it, once; land where it is if that does not end.
                    self._log.warning("the autopilot is landing or returning: waiting")
                    await link.wait_landed(min(remaining, o.land_timeout_s))
                    self.landed = True
                else:
                    self._log.warning("landing the vehicle (attempt %d%s)", self.secure_attempts,
                                      ", NAV_LAND refused: by the LAND mode" if land_refused
                                      else "")
                    if land_refused:
                        await link.land_by_mode()
                    else:
                        await link.land()
                    self._recorder.record("land", attempt=self.secure_attempts,
                                          by_mode=land_refused)
                    self._recorder.set_state("landing")
                    await link.wait_landed(min(remaining, o.land_timeout_s))
                    self.landed = True
                    self._recorder.set_state("landed")
            except LinkError as exc:
                problem = str(exc)
                land_refused = land_refused or (exc.step == "land" and not link.on_ground())
                self._log.warning("securing the vehicle: %s; trying again", exc)
                await asyncio.sleep(0.3)

    async def _disarm(self, wait_s: float) -> None:
        """On the ground: the autopilot's own disarm, or ours after `wait_s`."""
        link = self._link
        try:
            await link.wait_disarmed(wait_s)
            return
        except LinkError:
            pass
        self._log.info("on the ground and still armed: disarming")
        await link.disarm()
        self._recorder.record("disarm", attempt=self.secure_attempts)
        await link.wait_disarmed(3.0)
