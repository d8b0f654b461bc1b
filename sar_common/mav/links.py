"""MAVLink link URLs, as both the autopilot's and the companion's `--link` read them.

`udpin://HOST:PORT`: bind HOST:PORT and answer whoever sends (MAVSDK's form; port 0 = any free
port). `udpout://HOST:PORT[?bind=PORT]`: send to HOST:PORT first, optionally from a fixed local
port. Also read: mavutil's `udpin:HOST:PORT` (a single colon), `udp://` and `udp-server://` for
udpin, `udp-client://` for udpout, `[v6 address]:PORT`. An empty host is 0.0.0.0 for udpin and
127.0.0.1 for udpout.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from typing import Literal

__all__ = ["LinkMode", "LinkUrl", "LinkUrlError"]

LinkMode = Literal["in", "out"]

_MODES: dict[str, LinkMode] = {
    "udpin": "in", "udp": "in", "udp-server": "in", "udpserver": "in",
    "udpout": "out", "udp-client": "out", "udpclient": "out",
}


class LinkUrlError(ValueError):
    """A link URL that cannot be parsed: names the URL and what is wrong with it."""

    def __init__(self, url: str, problem: str) -> None:
        self.url = url
        self.problem = problem
        super().__init__(f"--link {url!r}: {problem}")


@dataclass(frozen=True)
class LinkUrl:
    """One UDP MAVLink link: `mode` "in" binds `host:port`, "out" sends to it.

    `bind_port` is the local source port of an "out" link (0: ephemeral).
    """

    mode: LinkMode
    host: str
    port: int
    bind_port: int = 0

    @classmethod
    def parse(cls, url: str, *, numeric_host: bool = False) -> LinkUrl:
        """Parse `url`; `numeric_host` refuses host names other than localhost (for a process
        that binds and sends without name lookups). Raises `LinkUrlError`."""
        text = url.strip()
        scheme, sep, rest = text.partition("://")
        if not sep:
            scheme, sep, rest = text.partition(":")
        if not sep:
            raise LinkUrlError(url, "expected SCHEME://HOST:PORT, e.g. udpin://0.0.0.0:14540 "
                                    "or udpout://127.0.0.1:14540")
        mode = _MODES.get(scheme.lower())
        if mode is None:
            raise LinkUrlError(url, f"unknown scheme {scheme!r} (use udpin or udpout)")
        rest, _, query = rest.partition("?")
        if rest.startswith("["):
            host, _, port_text = rest[1:].partition("]:")
        else:
            host, _, port_text = rest.rpartition(":")
        host = host or ("0.0.0.0" if mode == "in" else "127.0.0.1")
        port = _port(url, "port", port_text)
        if mode == "out" and port == 0:
            raise LinkUrlError(url, "port 0 out of range (a udpout link needs a port to send to)")
        if numeric_host and host != "localhost":
            try:
                ipaddress.ip_address(host)
            except ValueError as exc:
                raise LinkUrlError(url, f"host {host!r} is not an IP address or localhost"
                                   ) from exc
        bind_port = 0
        for item in filter(None, query.split("&")):
            key, _, value = item.partition("=")
            if key != "bind" or mode != "out":
                raise LinkUrlError(url, f"unknown option {item!r} (only bind=PORT on udpout)")
            bind_port = _port(url, "bind port", value)
        return cls(mode, host, port, bind_port)

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        bind = f"?bind={self.bind_port}" if self.bind_port else ""
        return f"udp{self.mode}://{host}:{self.port}{bind}"


def _port(url: str, what: str, text: str) -> int:
    try:
        port = int(text)
    except ValueError as exc:
        raise LinkUrlError(url, f"{what} {text!r} is not a number") from exc
    if not 0 <= port <= 65535:
        raise LinkUrlError(url, f"{what} {port} out of range")
    return port
