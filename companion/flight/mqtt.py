"""MQTT reporting to the ground (docs/DESIGN.md section 7): status, events, telemetry, commands.

One `Reporter` owns the broker connection in a background task. The flight never waits on the
broker: `status`, `event` and `telemetry` return at once. Events are kept in an outbox and only
dropped from it after the broker acknowledged them (QoS 1), so a broker outage loses nothing:
they go out, in order, when the broker is back (at least once; each event carries an `id` so a
subscriber can drop a duplicate). Only the latest status is kept (it is retained anyway);
telemetry is QoS 0 and is not kept while the broker is away; of the belief (QoS 0, retained)
only the latest is kept.

Operator commands count only when given during the flight: a retained message on the cmd topic
(left on the broker, perhaps by an earlier flight's operator) and a JSON command whose `t`
(Unix seconds) is older than the flight are ignored and counted (`ignored_commands`).
"""

from __future__ import annotations

import asyncio
import collections
import json
import logging
import math
import random
import ssl
import time
from dataclasses import dataclass, field
from typing import Any, Literal
from urllib.parse import urlsplit

import aiomqtt

__all__ = ["COMMANDS", "BrokerUrl", "Command", "Reporter", "command_time", "parse_command",
           "stop_task", "topics"]

COMMAND_CLOCK_SKEW_S = 2.0
"""A command stamped up to this long before the flight began still counts (clock skew)."""

Command = Literal["abort", "land", "rtl"]
COMMANDS: tuple[Command, ...] = ("abort", "land", "rtl")


@dataclass(frozen=True)
class BrokerUrl:
    """`mqtt://[USER@]HOST[:PORT]` (port 1883) or, over TLS, `mqtts://[USER@]HOST[:PORT]`
    (port 8883). A password never goes in the URL (it would show in process lists and logs):
    the CLI reads it from a file or the environment (`companion.flight.mqtt_auth`)."""

    host: str
    port: int
    tls: bool = False
    username: str | None = None

    @classmethod
    def parse(cls, url: str) -> BrokerUrl:
        parts = urlsplit(url if "://" in url else f"mqtt://{url}")
        if parts.scheme not in ("mqtt", "tcp", "mqtts", "ssl") or not parts.hostname:
            raise ValueError(f"--mqtt: expected mqtt://[USER@]HOST[:PORT] or "
                             f"mqtts://[USER@]HOST[:PORT], got {_redact(url)!r}")
        if parts.password is not None:
            raise ValueError(f"--mqtt: {_redact(url)!r}: no password in the URL; give it with "
                             "--mqtt-password-file or the SAR_MQTT_PASSWORD environment variable")
        tls = parts.scheme in ("mqtts", "ssl")
        try:
            port = parts.port or (8883 if tls else 1883)
        except ValueError as exc:
            raise ValueError(f"--mqtt: bad port in {_redact(url)!r}") from exc
        return cls(parts.hostname, port, tls, parts.username or None)

    def __str__(self) -> str:
        user = f"{self.username}@" if self.username else ""
        return f"{'mqtts' if self.tls else 'mqtt'}://{user}{self.host}:{self.port}"


def _redact(url: str) -> str:
    """`url` with any password replaced, for error messages."""
    scheme, sep, rest = url.partition("://")
    creds, at, host = rest.rpartition("@")
    if sep and at and ":" in creds:
        return f"{scheme}://{creds.split(':', 1)[0]}:***@{host}"
    return url


def topics(uav: str) -> dict[str, str]:
    """The five topics of one drone."""
    return {k: f"sar/{uav}/{k}" for k in ("status", "events", "telemetry", "cmd", "belief")}


def parse_command(payload: bytes) -> Command:
    """`abort`, `land` or `rtl`, as plain text or `{"cmd": ...}`; ValueError otherwise."""
    try:
        text = payload.decode("utf-8").strip()
    except UnicodeDecodeError as exc:
        raise ValueError("not UTF-8") from exc
    word: Any = text
    if text.startswith("{"):
        try:
            word = json.loads(text).get("cmd")
        except (json.JSONDecodeError, AttributeError) as exc:
            raise ValueError(f"bad JSON command {text[:60]!r}") from exc
    if isinstance(word, str) and word.lower() in COMMANDS:
        return word.lower()  # type: ignore[return-value]
    raise ValueError(f"unknown command {text[:60]!r} (expected one of {', '.join(COMMANDS)})")


def command_time(payload: bytes) -> float | None:
    """The `t` (Unix seconds) of a JSON command, None if it has none (plain text, no `t`)."""
    try:
        body = json.loads(payload)
    except (ValueError, RecursionError):
        return None
    t = body.get("t") if isinstance(body, dict) else None
    if isinstance(t, bool) or not isinstance(t, int | float):
        return None
    try:
        value = float(t)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


@dataclass
class _Outgoing:
    topic: str
    payload: bytes
    qos: int
    retain: bool
    created_mono: float = field(default_factory=time.monotonic)


class Reporter:
    """The companion's MQTT side. Use as `async with Reporter(...) as reporter:`."""

    def __init__(self, *, url: BrokerUrl, uav: str, logger: logging.Logger,
                 client_id: str | None = None, publish_timeout_s: float = 3.0,
                 backoff_min_s: float = 0.2, backoff_max_s: float = 3.0,
                 rng: random.Random | None = None, password: str | None = None,
                 tls_context: ssl.SSLContext | None = None) -> None:
        if backoff_min_s <= 0 or backoff_max_s < backoff_min_s:
            raise ValueError("need 0 < backoff_min_s <= backoff_max_s")
        if password is not None and url.username is None:
            raise ValueError(f"an MQTT password without a user name in {url}")
        if tls_context is not None and not url.tls:
            raise ValueError(f"a TLS context for the plain-text broker URL {url} "
                             "(use mqtts://)")
        self.url = url
        self._password = password
        self._tls = tls_context if tls_context is not None or not url.tls else \
            ssl.create_default_context()
        self.uav = uav
        self.topics = topics(uav)
        self._log = logger
        self._client_id = client_id or f"companion-{uav}-{random.getrandbits(32):08x}"
        self._publish_timeout_s = publish_timeout_s
        self._backoff = (backoff_min_s, backoff_max_s)
        self._rng = rng or random.Random()
        self._events: collections.deque[_Outgoing] = collections.deque()
        self._status: _Outgoing | None = None
        self._belief: _Outgoing | None = None
        self._telemetry: collections.deque[_Outgoing] = collections.deque(maxlen=4)
        self._wake = asyncio.Event()
        self._idle = asyncio.Event()
        self._idle.set()
        self._event_id = 0
        self._task: asyncio.Task[None] | None = None
        self.connected = False
        self.commands: asyncio.Queue[Command] = asyncio.Queue()
        self.started_wall = time.time()
        """When this flight's reporter was made (Unix s): older commands are ignored."""
        self.delivered_events = 0
        self.dropped_commands = 0
        self.ignored_commands: collections.Counter[str] = collections.Counter()
        """Commands not obeyed because they were not given during this flight, by reason:
        `retained` (left on the broker), `older_than_flight` (a JSON `t` before it began)."""
        self.failed_connects = 0
        """Connections to the broker that failed or broke."""

    # -- the flight's side: never blocks ------------------------------------------------------

    def status(self, state: str, **fields: Any) -> None:
        """Replace the retained status (QoS 1): only the latest one is kept while offline."""
        body = {"state": state, "t": time.time(), **fields}
        self._status = _Outgoing(self.topics["status"], _dump(body), 1, True)
        self._kick()

    def event(self, kind: str, **fields: Any) -> dict[str, Any]:
        """Queue an event (QoS 1); kept until the broker acknowledged it. Returns the body."""
        self._event_id += 1
        body = {"event": kind, "id": self._event_id, "uav": self.uav, "t": time.time(), **fields}
        self._events.append(_Outgoing(self.topics["events"], _dump(body), 1, False))
        self._kick()
        return body

    def telemetry(self, **fields: Any) -> None:
        """Send telemetry (QoS 0) if the broker is there; dropped while it is not."""
        if self.connected:
            body = {"t": time.time(), **fields}
            self._telemetry.append(_Outgoing(self.topics["telemetry"], _dump(body), 0, False))
            self._kick()

    def belief(self, **fields: Any) -> None:
        """Replace the belief to send (QoS 0, retained): only the latest one is kept."""
        body = {"t": time.time(), **fields}
        self._belief = _Outgoing(self.topics["belief"], _dump(body), 0, True)
        self._kick()

    @property
    def pending_events(self) -> int:
        return len(self._events)

    async def flush(self, timeout_s: float) -> bool:
        """Wait until every queued event and the status are acknowledged; False on timeout."""
        try:
            await asyncio.wait_for(self._idle.wait(), timeout_s)
        except TimeoutError:
            return False
        return True

    # -- the connection ---------------------------------------------------------------------

    async def __aenter__(self) -> Reporter:
        self._task = asyncio.create_task(self._run(), name="mqtt-reporter")
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._task is not None and not await stop_task(self._task):
            self._log.warning("MQTT: the connection task did not stop; left behind")

    def _kick(self) -> None:
        self._idle.clear()
        self._wake.set()

    def _has_work(self) -> bool:
        return bool(self._events or self._status or self._belief or self._telemetry)

    async def _run(self) -> None:
        delay = self._backoff[0]
        outage_since: float | None = None
        while True:
            try:
                async with aiomqtt.Client(self.url.host, self.url.port,
                                          identifier=self._client_id, keepalive=5,
                                          timeout=self._publish_timeout_s,
                                          username=self.url.username,
                                          password=self._password,
                                          tls_context=self._tls) as client:
                    self.connected = True
                    delay = self._backoff[0]
                    if outage_since is not None:
                        self._log.warning("MQTT broker %s is back after %.1f s; delivering %d "
                                          "queued event(s)", self.url,
                                          time.monotonic() - outage_since, len(self._events))
                    else:
                        self._log.info("MQTT connected to %s", self.url)
                    outage_since = None
                    await client.subscribe(self.topics["cmd"], qos=1)
                    async with asyncio.TaskGroup() as tg:
                        tg.create_task(self._send_loop(client))
                        tg.create_task(self._receive_loop(client))
            except* Exception as group:
                self.connected = False
                self.failed_connects += 1
                self._telemetry.clear()
                _network, other = group.split((aiomqtt.MqttError, OSError, TimeoutError))
                if other is not None:
                    # A bug here must not end reporting for the rest of the flight.
                    self._log.error("MQTT reporter error (%s); reconnecting", _first(group))
                if outage_since is None:
                    outage_since = time.monotonic()
                    self._log.warning("MQTT broker %s unreachable (%s); the flight goes on, "
                                      "%d event(s) queued for later", self.url,
                                      _first(group), len(self._events))
            self.connected = False
            await asyncio.sleep(delay * (0.5 + self._rng.random()))
            delay = min(delay * 2, self._backoff[1])

    async def _send_loop(self, client: aiomqtt.Client) -> None:
        while True:
            if not self._has_work():
                self._idle.set()
                self._wake.clear()
                await self._wake.wait()
                continue
            if self._status is not None:
                out = self._status
                await self._publish(client, out)
                if self._status is out:
                    self._status = None
            elif self._events:
                out = self._events[0]
                await self._publish(client, out)
                # Only now is it safe to forget it: the broker has acknowledged it.
                self._events.popleft()
                self.delivered_events += 1
            elif self._belief is not None:
                out = self._belief
                await self._publish(client, out)
                if self._belief is out:
                    self._belief = None
            else:
                out = self._telemetry.popleft()
                await self._publish(client, out)

    async def _publish(self, client: aiomqtt.Client, out: _Outgoing) -> None:
        await client.publish(out.topic, out.payload, qos=out.qos, retain=out.retain,
                             timeout=self._publish_timeout_s)

    async def _receive_loop(self, client: aiomqtt.Client) -> None:
        async for message in client.messages:
            payload = message.payload if isinstance(message.payload, bytes) else \
                str(message.payload).encode()
            try:
                cmd = parse_command(payload)
            except ValueError as exc:
                self.dropped_commands += 1
                self._log.warning("dropped garbage on %s: %s", message.topic, exc)
                continue
            stale = self._stale(message.retain, payload)
            if stale is not None:
                self.ignored_commands[stale] += 1
                self._log.warning("operator command %r ignored: %s", cmd, stale.replace("_", " "))
                continue
            self._log.warning("operator command %r received", cmd)
            self.commands.put_nowait(cmd)

    def _stale(self, retained: bool, payload: bytes) -> str | None:
        """Why a command was not given during this flight (None: it was)."""
        if retained:
            return "retained"
        t = command_time(payload)
        if t is not None and t < self.started_wall - COMMAND_CLOCK_SKEW_S:
            return "older_than_flight"
        return None


def _dump(body: dict[str, Any]) -> bytes:
    return json.dumps(body, separators=(",", ":")).encode()


def _first(group: BaseExceptionGroup[Any]) -> str:
    exc: BaseException = group
    while isinstance(exc, BaseExceptionGroup) and exc.exceptions:
        exc = exc.exceptions[0]
    return f"{type(exc).__name__}: {exc}"


async def stop_task(task: asyncio.Task[Any], *, timeout_s: float = 5.0) -> bool:
    """Cancel a connection task and wait for it to end, `timeout_s` at the most, then cancel it
    once more: a reconnect loop can catch a cancel that aiomqtt turned into its own error while
    connecting (seen: a ground bridge stopped during its connect never ended), and the process
    must still stop. True when the task ended (its outcome retrieved)."""
    for wait_s in (timeout_s, 1.0):
        task.cancel()
        done, _ = await asyncio.wait({task}, timeout=wait_s)
        if done:
            if not task.cancelled():
                task.exception()  # retrieved: nothing to report at shutdown
            return True
    return False
