"""Zenoh RSS input on loopback: hand-off to asyncio, fresh samples, malformed payloads dropped."""

from __future__ import annotations

import asyncio
import logging
import time
import uuid
from typing import Any

import pytest
import zenoh
from testkit import free_port, wait_until_async

from companion.flight.rss import MAX_SEQ_JUMP, RssInput, RssSilent, mean_dbm
from sar_common.drops import DropReport
from sar_common.zenoh import RssSample, rss_key, zenoh_config

LOG = logging.getLogger("test.rss")


def sample(seq: int, rss: float, t: float | None = None) -> bytes:
    return RssSample(t=seq * 0.05 if t is None else t, seq=seq, rss_dbm=rss,
                     frequency_hz=2.4e9, heading_deg=90.0, antenna="directional").to_json()


def test_mean_is_of_power() -> None:
    assert mean_dbm([-40.0]) == -40.0
    assert mean_dbm([-40.0, -40.0]) == pytest.approx(-40.0)
    assert mean_dbm([-30.0, -40.0]) == pytest.approx(-32.596, abs=1e-3)


async def test_fresh_samples_and_malformed_dropped() -> None:
    port = free_port()
    key = rss_key(f"t{uuid.uuid4().hex[:6]}")
    sub_session = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
    pub_session = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    rss = RssInput(sub_session, key, loop=asyncio.get_running_loop(), logger=LOG,
                   report_s=0.2)
    reports: list[DropReport] = []
    rss.on_dropped = reports.append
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
        assert rss.drops.by_reason == {"not_json": 1, "malformed": 3}
        await wait_until_async(lambda: sum(r.count for r in reports) == 4, 5,
                               "the 4 drops reported on the event loop")
        assert all(r.last_problem and r.total <= 4 for r in reports)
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


class _Pair:
    """A subscriber session with an `RssInput` and a publisher session on loopback."""

    def __init__(self, **kw: Any) -> None:
        port = free_port()
        self.key = rss_key(f"t{uuid.uuid4().hex[:6]}")
        self.sub = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
        self.pub_session = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
        self.rss = RssInput(self.sub, self.key, loop=asyncio.get_running_loop(), logger=LOG,
                            **kw)
        self.reports: list[DropReport] = []
        self.rss.on_dropped = self.reports.append
        self.rss.start()
        self.pub = self.pub_session.declare_publisher(self.key)

    async def __aenter__(self) -> _Pair:
        await wait_until_async(lambda: self.pub.matching_status.matching, 10, "the subscriber")
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.rss.close()
        self.pub_session.close()
        self.sub.close()


async def test_future_samples_and_backward_sequence_numbers_are_refused() -> None:
    async with _Pair() as z:
        rss = z.rss
        rss.horizon = lambda: 10.0
        z.pub.put(sample(1, -50.0, t=9.0))
        z.pub.put(sample(2, -50.0, t=10.5))     # from the future
        z.pub.put(sample(1, -50.0, t=9.1))      # seq 1 again: a replay
        z.pub.put(sample(1 + MAX_SEQ_JUMP + 1, -50.0, t=9.2))  # a jump too far ahead
        z.pub.put(sample(3, -50.0, t=9.3))      # forward: taken (2 was never taken)
        await wait_until_async(lambda: rss.received == 2, 5, "the two good samples")
        await wait_until_async(lambda: rss.dropped == 3, 5, "the three refused")
        assert rss.drops.by_reason == {"future": 1, "out_of_order": 2}
        assert rss.latest is not None and rss.latest.sample.seq == 3
        rss.horizon = lambda: None              # no bound known: the future is not judged
        z.pub.put(sample(4, -50.0, t=99.0))
        await wait_until_async(lambda: rss.received == 3, 5, "the unbounded sample")


def test_a_source_silent_long_enough_may_start_its_sequence_again() -> None:
    rss = RssInput(None, "k", loop=asyncio.new_event_loop(), logger=LOG,  # type: ignore[arg-type]
                   restart_s=1.0)
    assert rss._sequence("k", None, 500, now=10.0) == ""
    assert rss._sequence("k", None, 1, now=10.5)            # too soon: out of order
    assert rss._sequence("k", "phone2", 1, now=10.5) == ""  # another transmitter: its own
    assert rss._sequence("k", None, 1, now=11.0) == ""      # silent 1 s: a restart
    assert rss._sequence("k", None, 2, now=11.1) == ""


async def test_a_flood_of_bad_samples_is_reported_once_per_period() -> None:
    async with _Pair(report_s=0.2, parse_per_s=10**6) as z:
        rss = z.rss
        t0 = time.monotonic()
        n = 3000
        for i in range(n):
            z.pub.put(b"[%d]" % i if i % 2 else sample(1, 300.0))
        await wait_until_async(lambda: rss.dropped == n, 20, "every bad sample counted")
        await wait_until_async(lambda: sum(r.count for r in z.reports) == n, 5, "reported")
        elapsed = time.monotonic() - t0
        assert len(z.reports) <= elapsed / 0.2 + 2, (len(z.reports), elapsed)
        assert rss.drops.by_reason == {"malformed": n // 2, "out_of_range": n // 2}
        assert z.reports[-1].total == n


async def test_over_the_parse_budget_samples_are_dropped_unread() -> None:
    async with _Pair(parse_per_s=50) as z:
        rss = z.rss
        t0 = time.monotonic()
        for _ in range(400):
            z.pub.put(b"{oops")
        await wait_until_async(lambda: rss.dropped == 400, 20, "every sample counted")
        elapsed = time.monotonic() - t0
        parsed = rss.drops.by_reason["not_json"]
        assert parsed + rss.drops.by_reason["flood"] == 400
        assert parsed <= 50 * (elapsed + 1), (parsed, elapsed)
