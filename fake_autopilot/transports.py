"""The autopilot's link transports: UDP (in and out) and TCP (server and client), on asyncio.

Each link hands the server whole MAVLink frames (`on_data(link_id, data, peer)`) and sends
frames with `send(frame, now)`. What each one answers:

- udpout: sends to HOST:PORT (looked up by name until found, then every `RESOLVE_EVERY_S`,
  since a container's address changes when it restarts) and reads whatever comes back;
- udpin: binds HOST:PORT and answers the peers the server `admit`s (with signing, only those
  that sent an accepted frame);
- tcpin: listens on HOST:PORT and sends to every connection, as ArduPilot SITL's TCP ports do;
- tcp: connects to HOST:PORT and connects again (backoff) whenever the connection is lost.

A TCP byte stream is cut into whole frames here (`mavlink_adapter.stream_cut`), so the server
sees the same thing as from a datagram.
"""

from __future__ import annotations

import asyncio
import logging
import socket
from collections.abc import Callable
from typing import Any

from fake_autopilot.mavlink_adapter import stream_cut
from sar_common.mav.links import LinkUrl

__all__ = ["LinkTransport", "open_transport"]

MAX_PEERS = 8
PEER_TIMEOUT_S = 30.0
RESOLVE_EVERY_S = 10.0
RETRY_S = (0.2, 2.0)          # reconnect / look-up backoff, wall seconds
MAX_STREAM_BUFFER = 1 << 16

OnData = Callable[[int, bytes, Any], None]


class LinkTransport:
    """One link: `await start()`, then `send`, `admit`, `close`. Counters in `counters`."""

    def __init__(self, link_id: int, spec: LinkUrl, on_data: OnData,
                 counters: dict[str, int], log: logging.Logger) -> None:
        self.link_id = link_id
        self.spec = spec
        self.on_data = on_data
        self.counters = counters
        self.log = log
        self.local: tuple[str, int] = ("", 0)
        self._tasks: list[asyncio.Task[None]] = []

    @property
    def url(self) -> str:
        host = self.local[0] if self.spec.mode == "in" else self.spec.host
        port = self.local[1] if self.spec.mode == "in" else self.spec.port
        return str(LinkUrl(self.spec.mode, host, port, 0, self.spec.transport))

    @property
    def has_peers(self) -> bool:
        return True

    async def start(self) -> None:
        raise NotImplementedError

    def send(self, frame: bytes, now: float) -> bool:
        """Send one frame; False if nobody could be sent to."""
        raise NotImplementedError

    def admit(self, peer: Any, now: float) -> None:
        """`peer` sent something worth answering (udpin only keeps a list)."""

    def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        self._tasks.clear()


async def _lookup(host: str, port: int, kind: int) -> tuple[Any, int]:
    """(sockaddr, family) of host:port; raises OSError when not found."""
    loop = asyncio.get_running_loop()
    infos = await loop.getaddrinfo(host, port, type=kind)
    family, _, _, _, addr = infos[0]
    return addr, family


class _UdpProto(asyncio.DatagramProtocol):
    def __init__(self, link: UdpLink) -> None:
        self.link = link

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.link.on_data(self.link.link_id, data, addr)

    def error_received(self, exc: Exception) -> None:
        # udpout with nobody listening yet: ICMP port unreachable. Harmless.
        self.link.counters["send_errors"] += 1


class UdpLink(LinkTransport):
    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.transport: asyncio.DatagramTransport | None = None
        self.peers: dict[Any, float] = {}
        self.dest: Any = None

    @property
    def has_peers(self) -> bool:
        return self.spec.mode == "out" or bool(self.peers)

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        spec = self.spec
        if spec.mode == "in":
            addr, family = await _lookup(spec.host, spec.port, socket.SOCK_DGRAM)
            local: tuple[Any, ...] = addr
        else:
            family = socket.AF_INET6 if ":" in spec.host else socket.AF_INET
            local = ("::" if family == socket.AF_INET6 else "0.0.0.0", spec.bind_port)
        transport, _ = await loop.create_datagram_endpoint(
            lambda: _UdpProto(self), local_addr=local, family=family)
        self.transport = transport
        sockname = transport.get_extra_info("sockname")
        self.local = (sockname[0], sockname[1])
        if spec.mode == "out":
            if spec.numeric:
                self.dest = (spec.host, spec.port)
            else:
                try:   # at once if the name is known; else keep looking in the background
                    self.dest, _ = await _lookup(spec.host, spec.port, socket.SOCK_DGRAM)
                except OSError:
                    self.log.warning("link %s: host %s not found yet; looking again",
                                     spec, spec.host)
                self._tasks.append(asyncio.create_task(self._resolve(family)))

    async def _resolve(self, family: int) -> None:
        delay = RETRY_S[0]
        while True:
            if self.dest is not None:
                await asyncio.sleep(RESOLVE_EVERY_S)
            try:
                infos = await asyncio.get_running_loop().getaddrinfo(
                    self.spec.host, self.spec.port, type=socket.SOCK_DGRAM, family=family)
            except OSError:
                self.counters["unresolved"] += 1
                await asyncio.sleep(delay)
                delay = min(2 * delay, RETRY_S[1])
                continue
            dest = infos[0][4]
            if dest != self.dest:
                self.log.info("link %s: %s is %s", self.spec, self.spec.host, dest[0])
            self.dest = dest
            delay = RETRY_S[0]

    def send(self, frame: bytes, now: float) -> bool:
        tr = self.transport
        if tr is None:
            return False
        if self.spec.mode == "out":
            if self.dest is None:
                self.counters["unresolved_drops"] += 1
                return False
            tr.sendto(frame, self.dest)
            return True
        for a in [a for a, t in self.peers.items() if now - t > PEER_TIMEOUT_S]:
            del self.peers[a]
        for addr in self.peers:
            tr.sendto(frame, addr)
        return bool(self.peers)

    def admit(self, peer: Any, now: float) -> None:
        if peer not in self.peers and len(self.peers) >= MAX_PEERS:
            del self.peers[min(self.peers, key=self.peers.__getitem__)]
        self.peers[peer] = now

    def close(self) -> None:
        super().close()
        if self.transport is not None:
            self.transport.close()
            self.transport = None


class _TcpProto(asyncio.Protocol):
    """One TCP connection: bytes in, cut into whole frames; frames out."""

    def __init__(self, link: TcpLink) -> None:
        self.link = link
        self.transport: asyncio.Transport | None = None
        self.buf = bytearray()
        self.peer: Any = None
        self.closed = asyncio.get_running_loop().create_future()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        self.peer = transport.get_extra_info("peername")
        self.link.conns.add(self)
        self.link.log.info("link %s: connection from %s", self.link.spec, self.peer)

    def data_received(self, data: bytes) -> None:
        self.buf += data
        cut = stream_cut(self.buf)
        if cut:
            chunk, self.buf = bytes(self.buf[:cut]), self.buf[cut:]
            self.link.on_data(self.link.link_id, chunk, self.peer)
        if len(self.buf) > MAX_STREAM_BUFFER:   # a frame never completes: resynchronise
            self.link.counters["stream_overflow"] += 1
            self.buf.clear()

    def connection_lost(self, exc: Exception | None) -> None:
        self.link.conns.discard(self)
        if not self.closed.done():
            self.closed.set_result(None)


class TcpLink(LinkTransport):
    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.conns: set[_TcpProto] = set()
        self.server: asyncio.Server | None = None

    @property
    def has_peers(self) -> bool:
        return bool(self.conns)

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        if self.spec.mode == "in":
            self.server = await loop.create_server(lambda: _TcpProto(self), self.spec.host,
                                                   self.spec.port, reuse_address=True)
            sockname = self.server.sockets[0].getsockname()
            self.local = (sockname[0], sockname[1])
        else:
            self._tasks.append(asyncio.create_task(self._connect_forever()))

    async def _connect_forever(self) -> None:
        loop = asyncio.get_running_loop()
        delay = RETRY_S[0]
        while True:
            try:
                _, proto = await loop.create_connection(lambda: _TcpProto(self),
                                                        self.spec.host, self.spec.port)
                delay = RETRY_S[0]
                await proto.closed
                self.log.warning("link %s: connection lost; connecting again", self.spec)
            except OSError:
                self.counters["connect_failures"] += 1
            await asyncio.sleep(delay)
            delay = min(2 * delay, RETRY_S[1])

    def send(self, frame: bytes, now: float) -> bool:
        sent = False
        for conn in list(self.conns):
            if conn.transport is not None and not conn.transport.is_closing():
                conn.transport.write(frame)
                sent = True
        return sent

    def close(self) -> None:
        super().close()
        for conn in list(self.conns):
            if conn.transport is not None:
                conn.transport.close()
        if self.server is not None:
            self.server.close()
            self.server = None


def open_transport(link_id: int, spec: LinkUrl, on_data: OnData, counters: dict[str, int],
                   log: logging.Logger) -> LinkTransport:
    cls = TcpLink if spec.transport == "tcp" else UdpLink
    return cls(link_id, spec, on_data, counters, log)

