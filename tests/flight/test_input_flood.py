"""A flood of bad RSS samples during a flight (issue 17's bar): 10 s at 10,000 messages a second
leave the victim found and the logs under 1 MB (it was 2.6 MB a second: one WARNING and one
flight-log record per sample dropped)."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

from flight_support import FP2, FlightStack
from testkit import wait_until

from sar_common.zenoh import rss_key, zenoh_config

RATE_HZ = 10_000
FLOOD_S = 10.0
GOOD = {"t": 1.0, "seq": 1, "rss_dbm": -40.0, "frequency_hz": 2.4e9, "heading_deg": 0.0,
        "antenna": "omni"}
JUNK = [b"{oops", b"[]", b"\xff" * 9,
        json.dumps({**GOOD, "rss_dbm": 300.0}).encode(),
        json.dumps({**GOOD, "rss_dbm": -1e308}).encode(),
        json.dumps(GOOD).replace('"seq": 1', '"seq": ' + "9" * 400).encode(),
        b"[" * 1000 + b"]" * 1000]


def _flood(pub: object, stop: threading.Event, sent: list[int]) -> None:
    """Publish JUNK round robin at RATE_HZ (in bursts of 100) for FLOOD_S seconds."""
    t0 = time.monotonic()
    n = 0
    while not stop.is_set() and time.monotonic() - t0 < FLOOD_S:
        due = int((time.monotonic() - t0) * RATE_HZ)
        while n < due:
            pub.put(JUNK[n % len(JUNK)])  # type: ignore[attr-defined]
            n += 1
        time.sleep(0.005)
    sent.append(n)


def test_a_flood_of_bad_samples_leaves_the_victim_found_and_the_logs_small(
        tmp_path: Path, policies: dict[str, Path]) -> None:
    import zenoh

    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"], personality="px4",
                     backend="pymavlink", speed=5.0) as stack:
        injector = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{stack.z_fly}"]))
        stop, sent = threading.Event(), []
        try:
            pub = injector.declare_publisher(rss_key(stack.uav))
            wait_until(lambda: pub.matching_status.matching, 20, "the companion's subscriber")
            stack.wait_steps(3)
            flood = threading.Thread(target=_flood, args=(pub, stop, sent), daemon=True)
            flood.start()
            flood.join(FLOOD_S + 30)
            code, summary = stack.result(180)
        finally:
            stop.set()
            injector.close()
    assert code == 0, stack.fly.text()[-2000:]
    assert summary["outcome"] == "found"
    # Most of the flood reached the companion and was counted, by reason.
    assert sent and sent[0] >= 0.9 * RATE_HZ * FLOOD_S
    assert summary["rss_dropped"] >= 0.5 * sent[0]
    reasons = summary["rss_dropped_reasons"]
    assert {"not_json", "malformed", "out_of_range"} <= set(reasons)
    assert sum(reasons.values()) == summary["rss_dropped"]
    # One record per reporting period, not per sample; both logs well under 1 MB.
    drops = stack.records("rss_dropped")
    assert sum(r["count"] for r in drops) == summary["rss_dropped"]
    assert len(drops) <= FLOOD_S + 40  # at most one a second, the flight included
    flight_logs = sorted(stack.out.glob("*/flight.jsonl"))
    assert flight_logs and flight_logs[-1].stat().st_size < 1_000_000
    assert stack.fly.log_path.stat().st_size < 1_000_000
