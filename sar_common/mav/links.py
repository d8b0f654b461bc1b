"""MAVLink link URLs, as both the autopilot's and the companion's `--link` read them.

`udpin://HOST:PORT`: bind HOST:PORT and answer whoever sends (MAVSDK's form; port 0 = any free
port). `udpout://HOST:PORT[?bind=PORT]`: send to HOST:PORT first, optionally from a fixed local
port. `tcpin://HOST:PORT`: listen for TCP connections (port 0 = any). `tcp://HOST:PORT` (also
`tcpout://`): connect to a TCP server, e.g. ArduPilot SITL's `tcp:127.0.0.1:5760`, and connect
again when it goes away. Also read: mavutil's single-colon forms (`udpin:HOST:PORT`,
`tcp:HOST:PORT`, `tcpin:HOST:PORT`), `udp://` and `udp-server://` for udpin, `udp-client://`
for udpout, `tcp-server://` for tcpin, `tcp-client://` for tcp, `[v6 address]:PORT`. HOST is an
IP address or a host name (looked up when the link opens, and again while it is not found). An
empty host is 0.0.0.0 for the listening forms and 127.0.0.1 for the others.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from typing import Literal

__all__ = ["LinkMode", "LinkUrl", "LinkUrlError", "Transport"]

LinkMode = Literal["in", "out"]
Transport = Literal["udp", "tcp"]

_MODES: dict[str, tuple[Transport, LinkMode]] = {
    "udpin": ("udp", "in"), "udp": ("udp", "in"), "udp-server": ("udp", "in"),
    "udpserver": ("udp", "in"),
    "udpout": ("udp", "out"), "udp-client": ("udp", "out"), "udpclient": ("udp", "out"),
    "tcpin": ("tcp", "in"), "tcp-server": ("tcp", "in"), "tcpserver": ("tcp", "in"),
    "tcp": ("tcp", "out"), "tcpout": ("tcp", "out"), "tcp-client": ("tcp", "out"),
    "tcpclient": ("tcp", "out"),
}


class LinkUrlError(ValueError):
    """A link URL that cannot be parsed: names the URL and what is wrong with it."""

    def __init__(self, url: str, problem: str) -> None:
        self.url = url
        self.problem = problem
        super().__init__(f"--link {url!r}: {problem}")


@dataclass(frozen=True)
class LinkUrl:
    """One MAVLink link: `mode` "in" binds `host:port` (UDP) or listens on it (TCP); "out"
    sends to it (UDP) or connects to it (TCP).

    `bind_port` is the local source port of a UDP "out" link (0: ephemeral).
    """

    mode: LinkMode
    host: str
    port: int
    bind_port: int = 0
    transport: Transport = "udp"

    @property
    def numeric(self) -> bool:
        """Is the host an IP address (no name to look up)?"""
        try:
            ipaddress.ip_address(self.host)
        except ValueError:
            return False
        return True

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
        kind = _MODES.get(scheme.lower())
        if kind is None:
            raise LinkUrlError(url, f"unknown scheme {scheme!r} (use udpin, udpout, tcpin or "
                                    "tcp)")
        transport, mode = kind
        rest, _, query = rest.partition("?")
        if rest.startswith("["):
            host, _, port_text = rest[1:].partition("]:")
        else:
            host, _, port_text = rest.rpartition(":")
        host = host or ("0.0.0.0" if mode == "in" else "127.0.0.1")
        port = _port(url, "port", port_text)
        if mode == "out" and port == 0:
            what = "udpout link needs a port to send to" if transport == "udp" else \
                "tcp link needs a port to connect to"
            raise LinkUrlError(url, f"port 0 out of range (a {what})")
        if not _host_ok(host):
            raise LinkUrlError(url, f"host {host!r} is not an IP address or a host name")
        if numeric_host and host != "localhost":
            try:
                ipaddress.ip_address(host)
            except ValueError as exc:
                raise LinkUrlError(url, f"host {host!r} is not an IP address or localhost"
                                   ) from exc
        bind_port = 0
        for item in filter(None, query.split("&")):
            key, _, value = item.partition("=")
            if key != "bind" or mode != "out" or transport != "udp":
                raise LinkUrlError(url, f"unknown option {item!r} (only bind=PORT on udpout)")
            bind_port = _port(url, "bind port", value)
        return cls(mode, host, port, bind_port, transport)

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        bind = f"?bind={self.bind_port}" if self.bind_port else ""
        scheme = f"udp{self.mode}" if self.transport == "udp" else (
            "tcpin" if self.mode == "in" else "tcp")
        return f"{scheme}://{host}:{self.port}{bind}"


def _host_ok(host: str) -> bool:
    try:
        ipaddress.ip_address(host)
        return True
    except ValueError:
        pass
    labels = host.rstrip(".").split(".")
    return all(0 < len(label) <= 63 and label[0] != "-" and label[-1] != "-"
               and all(c.isalnum() or c in "-_" for c in label) for label in labels)


def _port(url: str, what: str, text: str) -> int:
    try:
        port = int(text)
    except ValueError as exc:
        raise LinkUrlError(url, f"{what} {text!r} is not a number") from exc
    if not 0 <= port <= 65535:
        raise LinkUrlError(url, f"{what} {port} out of range")
    return port
