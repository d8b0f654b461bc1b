"""How a flight ends once the search is over: land, return to launch, or hover and then land.

Once a finisher has begun (`finishing`), the supervisor no longer interrupts: an operator
command goes to the hover, and a lost link shows as a landing that does not finish.
"""

from __future__ import annotations

import asyncio
import logging

from companion.flight.link import Link
from companion.flight.mqtt import Command
from companion.flight.options import FlightOptions
from companion.flight.recorder import FlightRecorder

__all__ = ["Finishers"]


class Finishers:
    """Land, return or hover for one flight; `finishing` once any of them has begun."""

    def __init__(self, *, link: Link, recorder: FlightRecorder,
                 commands: asyncio.Queue[Command], options: FlightOptions,
                 logger: logging.Logger) -> None:
        self._link = link
        self._recorder = recorder
        self._commands = commands
        self._opt = options
        self._log = logger
        self.finishing = False

    def begin(self) -> None:
        """The search is over: from now on nothing interrupts the flight's end."""
        self.finishing = True

    async def land(self) -> None:
        """Land where the vehicle is and wait until it is down."""
        self.begin()
        await self._link.land()
        self._recorder.record("land")
        await self._link.wait_landed(self._opt.land_timeout_s)
        self._recorder.set_state("landed")

    async def rtl(self) -> None:
        """Return to the take-off point, land there, wait until it is down."""
        self.begin()
        await self._link.return_to_launch()
        self._recorder.set_state("returning")
        await self._link.wait_landed(self._opt.land_timeout_s)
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
