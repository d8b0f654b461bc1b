"""MQTT to the page and the operator's commands back: the ground's one broker connection.

The browser never talks to the broker (Debian's Mosquitto 2.0.11 opens no websockets listener
here, and the broker's password stays on the server): `MqttBridge` subscribes to every drone's
status, telemetry, events and belief, folds them into a `GroundView`, and hands each update to
every page's queue; `command` publishes an operator command on `sar/<uav>/cmd` with the
ground's own credentials. One `async with` owns the connection, reconnecting with jittered
backoff when the broker goes away.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import random
import ssl
from typing import Any

import aiomqtt

from companion.flight.mqtt import BrokerUrl, Command, stop_task
from companion.ground.view import KINDS, GroundView

__all__ = ["BrokerDown", "MqttBridge", "UnknownDrone"]

PAGE_QUEUE = 2000
"""Updates kept for a page that reads slowly; past that it is disconnected (it reconnects)."""


class BrokerDown(RuntimeError):
    """A command cannot go out: the ground is not connected to the broker."""


class UnknownDrone(ValueError):
    """A command for a drone the ground has never heard of."""

    def __init__(self, uav: str) -> None:
        self.uav = uav
        super().__init__(f"unknown drone {uav!r}")


class MqttBridge:
    """Use as `async with MqttBridge(...) as bridge:`; pages `subscribe()` to its updates."""

    def __init__(self, *, url: BrokerUrl, view: GroundView, logger: logging.Logger,
                 password: str | None = None, tls_context: ssl.SSLContext | None = None,
                 client_id: str | None = None, backoff_min_s: float = 0.2,
                 backoff_max_s: float = 3.0, rng: random.Random | None = None) -> None:
        if password is not None and url.username is None:
            raise ValueError(f"an MQTT password without a user name in {url}")
        if backoff_min_s <= 0 or backoff_max_s < backoff_min_s:
            raise ValueError("need 0 < backoff_min_s <= backoff_max_s")
        self.url = url
        self.view = view
        self._log = logger
        self._password = password
        self._tls = tls_context if tls_context is not None or not url.tls else \
            ssl.create_default_context()
        self._rng = rng or random.Random()
        self._client_id = client_id or f"ground-{self._rng.getrandbits(32):08x}"
        self._backoff = (backoff_min_s, backoff_max_s)
        self._client: aiomqtt.Client | None = None
        self._pages: set[asyncio.Queue[dict[str, Any] | None]] = set()
        self._task: asyncio.Task[None] | None = None
        self.connected = asyncio.Event()

    # -- pages ----------------------------------------------------------------------------------

    def subscribe(self) -> asyncio.Queue[dict[str, Any] | None]:
        """A queue of updates for one page (None: it fell behind and must reconnect)."""
        queue: asyncio.Queue[dict[str, Any] | None] = asyncio.Queue(PAGE_QUEUE)
        self._pages.add(queue)
        return queue

    def unsubscribe(self, queue: asyncio.Queue[dict[str, Any] | None]) -> None:
        self._pages.discard(queue)

    def _broadcast(self, update: dict[str, Any]) -> None:
        for queue in list(self._pages):
            try:
                queue.put_nowait(update)
            except asyncio.QueueFull:
                self._pages.discard(queue)
                with contextlib.suppress(asyncio.QueueFull):
                    queue.get_nowait()
                    queue.put_nowait(None)

    # -- commands -------------------------------------------------------------------------------

    async def command(self, uav: str, cmd: Command) -> list[str]:
        """Publish `cmd` to one drone, or to every drone heard of for `uav == "all"`; the
        topics it went to. `UnknownDrone`, `BrokerDown`."""
        if uav == "all":
            targets = sorted(self.view.uavs)
        elif uav in self.view.uavs:
            targets = [uav]
        else:
            raise UnknownDrone(uav)
        client = self._client
        if client is None or not self.connected.is_set():
            raise BrokerDown(f"not connected to the MQTT broker {self.url}")
        sent = []
        for target in targets:
            topic = f"sar/{target}/cmd"
            try:
                await client.publish(topic, json.dumps({"cmd": cmd}), qos=1, timeout=5.0)
            except (aiomqtt.MqttError, TimeoutError) as exc:
                raise BrokerDown(f"publishing on {topic}: {exc}") from exc
            self._log.warning("operator command %r sent on %s", cmd, topic)
            sent.append(topic)
        return sent

    def _deliver(self, topic: str, payload: bytes) -> None:
        try:
            updates = self.view.apply(topic, payload)
        except Exception:  # a bug in the view must not end the ground's link to the broker
            self._log.exception("dropped a message on %s", topic)
            return
        for update in updates:
            self._broadcast(update)

    # -- the connection -------------------------------------------------------------------------

    async def __aenter__(self) -> MqttBridge:
        self._task = asyncio.create_task(self._run(), name="ground-mqtt")
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._task is not None and not await stop_task(self._task):
            self._log.warning("MQTT: the connection task did not stop; left behind")

    async def _run(self) -> None:
        delay = self._backoff[0]
        while True:
            try:
                async with aiomqtt.Client(self.url.host, self.url.port,
                                          identifier=self._client_id, keepalive=5,
                                          username=self.url.username,
                                          password=self._password,
                                          tls_context=self._tls) as client:
                    for kind in KINDS:
                        await client.subscribe(f"sar/+/{kind}", qos=1)
                    self._client = client
                    self.connected.set()
                    self._broadcast({"type": "broker", "connected": True})
                    self._log.info("MQTT connected to %s", self.url)
                    delay = self._backoff[0]
                    async for message in client.messages:
                        payload = message.payload if isinstance(message.payload, bytes) \
                            else str(message.payload).encode()
                        self._deliver(message.topic.value, payload)
            except (aiomqtt.MqttError, OSError, TimeoutError) as exc:
                if self.connected.is_set() or delay == self._backoff[0]:
                    self._log.warning("MQTT broker %s unreachable (%s); retrying", self.url,
                                      exc)
            self._client = None
            if self.connected.is_set():
                self.connected.clear()
                self._broadcast({"type": "broker", "connected": False})
            await asyncio.sleep(delay * (0.5 + self._rng.random()))
            delay = min(delay * 2, self._backoff[1])
