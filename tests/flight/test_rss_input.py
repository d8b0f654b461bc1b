"""Zenoh RSS input on loopback: hand-off to asyncio, fresh samples, malformed payloads dropped."""

from __future__ import annotations

import asyncio
import logging
import time
import uuid

import pytest
import zenoh
from testkit import free_port, wait_until_async

from companion.flight.rss import RssInput, RssSilent, mean_dbm
from sar_common.zenoh import RssSample, rss_key, zenoh_config

LOG = logging.getLogger("test.rss")


def sample(seq: int, rss: float) -> bytes:
    return RssSample(t=seq * 0.05, seq=seq, rss_dbm=rss, frequency_hz=2.4e9, heading_deg=90.0,
                     antenna="directional").to_json()


def test_mean_is_of_power() -> None:
    assert mean_dbm([-40.0]) == -40.0
    assert mean_dbm([-40.0, -40.0]) == pytest.approx(-40.0)
    assert mean_dbm([-30.0, -40.0]) == pytest.approx(-32.596, abs=1e-3)


async def test_fresh_samples_and_malformed_dropped(caplog: pytest.LogCaptureFixture) -> None:
    port = free_port()
    key = rss_key(f"t{uuid.uuid4().hex[:6]}")
    sub_session = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
    pub_session = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    rss = RssInput(sub_session, key, loop=asyncio.get_running_loop(), logger=LOG)
    problems: list[str] = []
    rss.on_dropped = problems.append
    rss.start()
    try:
        pub = pub_session.declare_publisher(key)
        await wait_until_async(lambda: pub.matching_status.matching, 10, "the subscriber to match")
        for junk in (b"not json", b"[1,2]", b'{"t": 0, "seq": 1}',
                     b'{"t":0,"seq":1,"rss_dbm":"loud","frequency_hz":1,"heading_deg":0,'
                     b'"antenna":"omni"}'):
            pub.put(junk)
        pub.put(sample(1, -50.0))
        await wait_until_async(lambda: rss.received == 1, 5, "the good sample")
        assert rss.dropped == 4
        assert "dropped a malformed RSS sample" in caplog.text
        await wait_until_async(lambda: len(problems) == 4, 5, "the 4 drops on the event loop")
        assert all(isinstance(p, str) and p for p in problems)
        mark = time.monotonic()
        # The only reading so far arrived before the mark: it is not fresh, and nothing else is.
        assert rss.latest is not None and rss.latest.sample.seq == 1
        with pytest.raises(RssSilent):
            await rss.fresh(mark, 1, timeout_s=0.3)
        # The next ones are: three arrive after the mark, and they are the ones averaged.
        task = asyncio.create_task(rss.fresh(mark, 3, timeout_s=5))
        for i, v in enumerate((-40.0, -40.0, -40.0)):
            pub.put(sample(2 + i, v))
        mean, readings = await task
        assert mean == pytest.approx(-40.0)
        assert [r.sample.seq for r in readings] == [2, 3, 4]
        assert all(r.received_mono > mark for r in readings)
        with pytest.raises(RssSilent, match="no RSS sample"):
            await rss.next_after(time.monotonic(), 0.1)
    finally:
        rss.close()
        pub_session.close()
        sub_session.close()
