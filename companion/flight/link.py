"""The autopilot link: choose a backend by name (`mavsdk`, `pymavlink`).

`Link` (the interface) and `LinkError` live in `link_base`, which is all the backends import;
they are re-exported here for the flight loop. Each backend is imported only when chosen, so a
pymavlink flight never loads the MAVSDK binding.
"""

from __future__ import annotations

import logging
from pathlib import Path

from companion.flight.link_base import Backend, Link, LinkError
from companion.flight.mavwire import LinkUrl

__all__ = ["BACKENDS", "Backend", "Link", "LinkError", "open_link"]

BACKENDS: tuple[Backend, ...] = ("mavsdk", "pymavlink")


def open_link(backend: str, url: str, *, logger: logging.Logger,
              tlog: Path | None = None) -> Link:
    """A backend by name; `ValueError` for an unknown backend or a bad URL."""
    parsed = LinkUrl.parse(url)
    if backend == "pymavlink":
        from companion.flight.link_pymavlink import PymavlinkLink
        return PymavlinkLink(parsed, logger=logger, tlog=tlog)
    if backend == "mavsdk":
        from companion.flight.link_mavsdk import MavsdkLink
        return MavsdkLink(parsed, logger=logger, tlog=tlog)
    raise ValueError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
