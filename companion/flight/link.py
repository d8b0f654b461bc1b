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
from sar_common.mav.signing import SigningKey

__all__ = ["BACKENDS", "Backend", "Link", "LinkError", "SIGNING_UNSUPPORTED", "open_link"]

BACKENDS: tuple[Backend, ...] = ("mavsdk", "pymavlink")

# Why a backend cannot sign (read from the installed library; see tests/flight/test_signing.py,
# which fails once the binding grows a signing API, so that it gets used).
SIGNING_UNSUPPORTED: dict[str, str] = {
    "mavsdk": "the mavsdk backend cannot sign: the installed MAVSDK binding (mavsdk 4.x, "
              "mavsdk.asyncio over libcmavsdk's C API) offers no MAVLink 2 signing; "
              "use --backend pymavlink with --signing-key",
}


def open_link(backend: str, url: str, *, logger: logging.Logger,
              tlog: Path | None = None, signing: SigningKey | None = None) -> Link:
    """A backend by name; `ValueError` for an unknown backend, a bad URL, or signing asked of
    a backend that cannot sign."""
    parsed = LinkUrl.parse(url)
    if signing is not None and backend in SIGNING_UNSUPPORTED:
        raise ValueError(f"--signing-key: {SIGNING_UNSUPPORTED[backend]}")
    if backend == "pymavlink":
        from companion.flight.link_pymavlink import PymavlinkLink
        return PymavlinkLink(parsed, logger=logger, tlog=tlog, signing=signing)
    if backend == "mavsdk":
        from companion.flight.link_mavsdk import MavsdkLink
        return MavsdkLink(parsed, logger=logger, tlog=tlog)
    raise ValueError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
