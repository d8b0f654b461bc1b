"""The companion's socket to the autopilot, by link URL: UDP (in, out) or TCP (client, server).

`open(loop, on_data)` starts it on the running loop; `on_data(data, peer)` is called on the
loop for every datagram or chunk of a TCP stream (the MAVLink parser downstream reassembles
frames across chunks). `send(frame)` may be called from any thread (MAVSDK calls it from its
own) and returns False while there is nobody to send to.

- udpin: bind HOST:PORT; send to the peer the wire last `follow`ed (the vehicle);
- udpout: send to HOST:PORT (looked up by name when opened);
- tcp: connect to HOST:PORT (ArduPilot SITL's `tcp:127.0.0.1:5760`), again after a loss;
- tcpin: listen on HOST:PORT; the latest connection is the vehicle.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import threading
from collections.abc import Callable
from typing import Any

from sar_common.mav.links import LinkUrl

__all__ = ["LinkSocket"]

OnData = Callable[[bytes, Any], None]
RETRY_S = (0.2, 2.0)
SEND_TIMEOUT_S = 1.0
MAX_READS = 32
"""Datagrams read per readiness callback before the event loop runs anything else."""


class LinkSocket:
    def __init__(self, url: LinkUrl, *, logger: logging.Logger) -> None:
        self.url = url
        self._log = logger
        self._loop: asyncio.AbstractEventLoop | None = None
        self._on_data: OnData | None = None
        self._sock: socket.socket | None = None        # UDP socket or TCP connection
        self._listener: socket.socket | None = None    # tcpin
        self._peer: Any = None
        self._lock = threading.Lock()
        self._task: asyncio.Task[None] | None = None
        self._closed = False

    # -- lifecycle -------------------------------------------------------------------------
    def open(self, loop: asyncio.AbstractEventLoop, on_data: OnData) -> None:
        """Bind, listen or start connecting; OSError naming the link if that fails."""
        self._loop, self._on_data = loop, on_data
        url = self.url
        try:
            if url.transport == "udp":
                self._open_udp(loop)
            elif url.mode == "in":
                self._open_tcp_server(loop)
            else:
                self._task = loop.create_task(self._connect_forever(), name="mavlink-tcp")
        except OSError as exc:
            self.close()
            raise OSError(exc.errno, f"cannot open MAVLink link {url}: {exc.strerror or exc}"
                          ) from exc

    def _open_udp(self, loop: asyncio.AbstractEventLoop) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        try:
            if self.url.mode == "in":
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind((self.url.host, self.url.port))
            else:
                sock.bind(("0.0.0.0", 0))
                self._peer = (socket.gethostbyname(self.url.host), self.url.port)
        except OSError:
            sock.close()
            raise
        self._sock = sock
        loop.add_reader(sock.fileno(), self._readable_udp)

    def _open_tcp_server(self, loop: asyncio.AbstractEventLoop) -> None:
        lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            lsock.bind((self.url.host, self.url.port))
            lsock.listen(4)
        except OSError:
            lsock.close()
            raise
        lsock.setblocking(False)
        self._listener = lsock
        loop.add_reader(lsock.fileno(), self._accept)

    def close(self) -> None:
        self._closed = True
        if self._task is not None:
            self._task.cancel()
            self._task = None
        self._drop_conn()
        if self._listener is not None:
            self._remove_reader(self._listener)
            self._listener.close()
            self._listener = None

    # -- TCP -------------------------------------------------------------------------------
    async def _connect_forever(self) -> None:
        loop = asyncio.get_running_loop()
        delay = RETRY_S[0]
        while not self._closed:
            if self._sock is None:
                sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                sock.setblocking(False)
                try:
                    await loop.sock_connect(sock, (self.url.host, self.url.port))
                except OSError as exc:
                    sock.close()
                    self._log.debug("MAVLink %s: %s", self.url, exc)
                    await asyncio.sleep(delay)
                    delay = min(2 * delay, RETRY_S[1])
                    continue
                self._log.info("MAVLink %s: connected", self.url)
                delay = RETRY_S[0]
                self._use_conn(sock, sock.getpeername())
            await asyncio.sleep(0.2)

    def _accept(self) -> None:
        if self._listener is None:
            return
        try:
            conn, addr = self._listener.accept()
        except (BlockingIOError, InterruptedError):
            return
        self._log.info("MAVLink %s: connection from %s", self.url, addr)
        self._drop_conn()
        self._use_conn(conn, addr)

    def _use_conn(self, conn: socket.socket, addr: Any) -> None:
        loop = self._loop
        if loop is None:
            conn.close()
            return
        conn.settimeout(SEND_TIMEOUT_S)   # sends from other threads wait this long at most
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with self._lock:
            self._sock, self._peer = conn, addr
        loop.add_reader(conn.fileno(), self._readable_tcp)

    def _drop_conn(self) -> None:
        with self._lock:
            sock, self._sock = self._sock, None
            if self.url.transport == "tcp":
                self._peer = None
        if sock is not None:
            self._remove_reader(sock)
            sock.close()

    def _remove_reader(self, sock: socket.socket) -> None:
        loop = self._loop
        if loop is not None and not loop.is_closed():
            with contextlib.suppress(ValueError, OSError):
                loop.remove_reader(sock.fileno())

    def _readable_tcp(self) -> None:
        sock = self._sock
        if sock is None:
            return
        try:
            data = sock.recv(65536)
        except (BlockingIOError, InterruptedError, TimeoutError):
            return
        except OSError as exc:
            data = b""
            self._log.debug("MAVLink %s: %s", self.url, exc)
        if not data:
            self._log.warning("MAVLink %s: connection closed", self.url)
            self._drop_conn()
            return
        if self._on_data is not None:
            self._on_data(data, self._peer)

    # -- UDP -------------------------------------------------------------------------------
    def _readable_udp(self) -> None:
        """At most `MAX_READS` datagrams, then back to the loop (called again while more are
        waiting): a flood on the port can slow the flight, never starve it."""
        sock = self._sock
        for _ in range(MAX_READS):
            if sock is None:
                return
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:  # e.g. ICMP port unreachable on a udpout link
                self._log.debug("MAVLink socket: %s", exc)
                return
            if self._on_data is not None:
                self._on_data(data, addr)

    def follow(self, peer: Any) -> None:
        """udpin: answer `peer` from now on (the wire calls this for the vehicle's frames)."""
        if self.url.transport == "udp" and self.url.mode == "in":
            self._peer = peer

    # -- sending (any thread) -----------------------------------------------------------------
    @property
    def has_peer(self) -> bool:
        return self._peer is not None

    def send(self, frame: bytes) -> bool:
        with self._lock:
            sock, peer = self._sock, self._peer
            if sock is None or peer is None:
                return False
            try:
                if self.url.transport == "udp":
                    sock.sendto(frame, peer)
                else:
                    sock.sendall(frame)
            except OSError as exc:
                self._log.debug("MAVLink send failed: %s", exc)
                return False
        return True
