"""The MQTT reporter against a real Mosquitto: topics, QoS, retained status, outages, commands."""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import time
import uuid

import aiomqtt
import pytest
from flight_support import Mosquitto, MqttRecorder, mosquitto
from testkit import free_port, wait_until_async

from companion.flight.mqtt import BrokerUrl, Reporter, parse_command

LOG = logging.getLogger("test.mqtt")


def test_parse_command() -> None:
    assert parse_command(b"abort") == "abort"
    assert parse_command(b" LAND\n") == "land"
    assert parse_command(b'{"cmd": "rtl"}') == "rtl"
    for junk in (b"", b"\xff\xfe", b"fly to the moon", b"{not json", b"[1]", b'{"cmd": 3}'):
        with pytest.raises(ValueError):
            parse_command(junk)


def test_broker_url() -> None:
    assert BrokerUrl.parse("mqtt://10.0.0.2:1884") == BrokerUrl("10.0.0.2", 1884)
    assert BrokerUrl.parse("localhost") == BrokerUrl("localhost", 1883)
    with pytest.raises(ValueError, match="--mqtt"):
        BrokerUrl.parse("http://x")


async def test_status_retained_events_and_commands() -> None:
    uav = f"t{uuid.uuid4().hex[:6]}"
    with mosquitto() as broker, MqttRecorder(broker.port, f"sar/{uav}/#") as rec:
        async with Reporter(url=BrokerUrl.parse(broker.url), uav=uav, logger=LOG) as rep:
            await wait_until_async(lambda: rep.connected, 10, "the reporter to connect")
            rep.status("searching", steps=3)
            rep.event("wall_blocked", action=2)
            assert await rep.flush(5)
            await wait_until_async(lambda: bool(rec.events("wall_blocked")), 5, "the event")
            # Garbage and a real command on the cmd topic: garbage is dropped, abort arrives.
            async with aiomqtt.Client("127.0.0.1", broker.port) as ground:
                await ground.publish(f"sar/{uav}/cmd", b"\x00garbage", qos=1)
                await ground.publish(f"sar/{uav}/cmd", b"abort", qos=1)
            cmd = await asyncio.wait_for(rep.commands.get(), 5)
            assert cmd == "abort"
            assert rep.dropped_commands == 1
        # The status is retained: a late subscriber still gets it.
        async with aiomqtt.Client("127.0.0.1", broker.port) as late:
            await late.subscribe(f"sar/{uav}/status", qos=1)
            msg = await asyncio.wait_for(anext(late.messages), 5)
            assert msg.retain
            body = json.loads(msg.payload)
            assert body["state"] == "searching" and body["steps"] == 3


async def test_no_broker_is_a_warning_not_a_crash(caplog: pytest.LogCaptureFixture) -> None:
    url = BrokerUrl("127.0.0.1", free_port())
    async with Reporter(url=url, uav="uav1", logger=LOG) as rep:
        rep.event("failsafe", reason="test")
        rep.telemetry(x=1.0)
        await wait_until_async(lambda: rep.failed_connects >= 1, 5, "a failed connection")
        assert "MQTT broker" in caplog.text and "unreachable" in caplog.text  # a warning
        assert not rep.connected
        assert rep.pending_events == 1
        assert not await rep.flush(0.2)


async def test_broker_outage_loses_no_event() -> None:
    """Stop Mosquitto mid-stream, keep reporting, start it again: every event arrives."""
    uav = f"t{uuid.uuid4().hex[:6]}"
    broker = Mosquitto()
    broker.start()
    try:
        with MqttRecorder(broker.port, f"sar/{uav}/events") as rec:
            async with Reporter(url=BrokerUrl.parse(broker.url), uav=uav, logger=LOG,
                                backoff_max_s=0.5) as rep:
                await wait_until_async(lambda: rep.connected, 10, "the reporter to connect")
                for i in range(5):
                    rep.event("tick", i=i)
                assert await rep.flush(5)
                broker.stop()
                await wait_until_async(lambda: not rep.connected, 10, "the reporter to notice")
                for i in range(5, 15):
                    rep.event("tick", i=i)
                    rep.telemetry(i=i)
                assert rep.pending_events == 10
                broker.start()
                assert await rep.flush(20), "queued events not delivered after the outage"
                await wait_until_async(lambda: len({e["id"] for e in rec.events("tick")}) == 15,
                                       20, "all 15 events at the subscriber")
        got = sorted({e["i"] for e in rec.events("tick")})
        assert got == list(range(15))
        first_seen = [e["i"] for e in rec.events("tick")]
        # In order, duplicates aside.
        assert sorted(dict.fromkeys(first_seen)) == list(dict.fromkeys(first_seen))
    finally:
        broker.stop()


async def test_retained_and_old_commands_are_ignored() -> None:
    """A retained `abort` left on the broker, and a command stamped before the flight, are not
    obeyed; a command given during the flight is."""
    import time

    uav = f"t{uuid.uuid4().hex[:6]}"
    topic = f"sar/{uav}/cmd"
    with mosquitto() as broker:
        async with aiomqtt.Client("127.0.0.1", broker.port) as ground:
            await ground.publish(topic, b"abort", qos=1, retain=True)
        async with Reporter(url=BrokerUrl.parse(broker.url), uav=uav, logger=LOG) as rep:
            await wait_until_async(lambda: rep.ignored_commands["retained"] == 1, 10,
                                   "the retained abort, ignored")
            async with aiomqtt.Client("127.0.0.1", broker.port) as ground:
                old = json.dumps({"cmd": "abort", "t": time.time() - 3600}).encode()
                await ground.publish(topic, old, qos=1)
                await ground.publish(topic, json.dumps({"cmd": "rtl", "t": time.time()}).encode(),
                                     qos=1)
                await ground.publish(topic, b"land", qos=1)
            got = [await asyncio.wait_for(rep.commands.get(), 5) for _ in range(2)]
            assert got == ["rtl", "land"] and rep.commands.empty()
            assert dict(rep.ignored_commands) == {"retained": 1, "older_than_flight": 1}


async def test_stop_task_ends_a_loop_that_swallows_one_cancel() -> None:
    """aiomqtt may turn a cancel during its connect into an MqttError, which a reconnect loop
    catches: stopping cancels once more after the bound, and never waits unbounded."""
    from companion.flight.mqtt import stop_task

    swallowed = asyncio.Event()

    async def reconnecting() -> None:
        while True:
            try:
                await asyncio.sleep(3600)  # "connecting"
            except asyncio.CancelledError:
                if swallowed.is_set():
                    raise  # the second cancel lands in the backoff: the loop ends
                swallowed.set()  # the first: turned into a library's own error, and caught

    task = asyncio.create_task(reconnecting())
    await asyncio.sleep(0)
    t0 = time.monotonic()
    assert await stop_task(task, timeout_s=0.3)
    assert swallowed.is_set() and task.cancelled() and time.monotonic() - t0 < 3.0

    release = asyncio.Event()

    async def deaf() -> None:
        while not release.is_set():
            with contextlib.suppress(asyncio.CancelledError):
                await asyncio.sleep(3600)

    stuck = asyncio.create_task(deaf())
    await asyncio.sleep(0)
    t0 = time.monotonic()
    assert not await stop_task(stuck, timeout_s=0.2)  # given up on, within the bound
    assert time.monotonic() - t0 < 3.0
    release.set()
    stuck.cancel()
    await asyncio.wait({stuck}, timeout=1.0)
    assert stuck.done()
