"""The receiver tests' support: a real Zenoh subscriber to the RSS key, and the readings
expected from a capture's schedule (`radiotap_captures`), computed from the schedule alone.

The expected readings are worked out here from what was written (times, powers, senders), not
by the receiver's own code, so the tests compare the receiver against the truth.
"""

from __future__ import annotations

import math
import statistics
import threading
from collections.abc import Iterable
from typing import Any

import zenoh
from radiotap_captures import Frame
from testkit import wait_until

from sar_common.zenoh import RssSample, rss_key, zenoh_config

__all__ = ["RssRecorder", "expected_readings"]

def expected_readings(frames: list[Frame], window_s: float, *, offset_db: float = 0.0,
                      macs: Iterable[str] = ()) -> list[tuple[int, str, float | None, int]]:
    """(window index, sender, median dBm or None, count) for every window of the capture, for
    the senders that count; a sender with no frame in a window gets (k, mac, None, 0).

    Windows start at the first frame (of any kind); every counted sender is followed from its
    first frame on (the tests' captures are shorter than the receiver's forget time)."""
    t_first = min(f.t for f in frames)
    last_k = max(math.floor((f.t - t_first) / window_s) for f in frames)
    per: dict[tuple[int, str], list[float]] = {}
    first_k: dict[str, int] = {m: 0 for m in macs}
    for f in frames:
        if not f.counts or (macs and f.mac not in macs):
            continue
        k = math.floor((f.t - t_first) / window_s)
        per.setdefault((k, f.mac), []).append(f.dbm + offset_db)
        first_k[f.mac] = min(first_k.get(f.mac, k), k)
    out = []
    for k in range(last_k + 1):
        for mac in sorted(first_k):
            if k < first_k[mac]:
                continue
            values = per.get((k, mac), [])
            out.append((k, mac, statistics.median(values) if values else None, len(values)))
    return out


class RssRecorder:
    """A real Zenoh subscriber to `sar/<uav>/rf/rss`, listening on `port`; keeps every sample."""

    def __init__(self, port: int, uav: str) -> None:
        self.endpoint = f"tcp/127.0.0.1:{port}"
        self.samples: list[RssSample] = []
        self.bad: list[str] = []
        self._lock = threading.Lock()
        self._session = zenoh.open(zenoh_config(listen=[self.endpoint]))
        self._sub = self._session.declare_subscriber(rss_key(uav), self._on_sample)
        self.session = self._session

    def _on_sample(self, sample: Any) -> None:
        try:
            parsed = RssSample.from_json(sample.payload.to_bytes())
        except ValueError as exc:
            with self._lock:
                self.bad.append(str(exc))
            return
        with self._lock:
            self.samples.append(parsed)

    def snapshot(self) -> list[RssSample]:
        with self._lock:
            return list(self.samples)

    def wait_for(self, n: int, timeout_s: float) -> list[RssSample]:
        wait_until(lambda: len(self.snapshot()) >= n, timeout_s, f"{n} RSS samples")
        return self.snapshot()

    def close(self) -> None:
        self._sub.undeclare()
        self._session.close()

    def __enter__(self) -> RssRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
