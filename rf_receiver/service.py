"""The receiver's loop: frames in, one `sar/<uav>/rf/rss` sample per sender per window out.

A thin shell over `frames.read_frame` and `windows.Windows`: it takes the source's frames and
ticks, closes windows as the capture clock passes, tags each reading with the vehicle's heading
and clock and hands the sample to `publish`. A frame that gives no reading is counted by its
`Drop` reason (the first of each reason is logged with what it means); nothing here raises on
a frame, whatever its bytes.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from rf_receiver.config import FrameRules, ReceiverConfig
from rf_receiver.frames import Drop, Heard, read_frame
from rf_receiver.heading import VehicleHeading
from rf_receiver.sources import Captured, Tick
from rf_receiver.windows import Reading, Windows
from sar_common.zenoh import RssSample

__all__ = ["DROP_MEANING", "ReceiverStats", "receive"]

DROP_MEANING = {
    Drop.NOT_80211: "truncated or corrupt frame (no radiotap + 802.11 headers)",
    Drop.NO_POWER: "radiotap header without dBm_AntSignal (the driver reports no power)",
    Drop.BAD_FCS: "frame check sequence failed (flagged by the adapter)",
    Drop.NOT_A_STATION: "control frame or an access point's frame (not a phone's)",
    Drop.FILTERED: "sender not on --mac, or on --ignore",
    Drop.OTHER_ANTENNA: "received on another antenna than --antenna",
}
WARN_EVERY_S = 5.0


@dataclass
class ReceiverStats:
    """Counters of one run."""

    frames: int = 0
    heard: int = 0
    dropped: Counter[Drop] = field(default_factory=Counter)
    published: int = 0
    null: int = 0
    untagged: int = 0
    late: int = 0


def receive(events: Iterable[Captured | Tick], *, config: ReceiverConfig,
            publish: Callable[[RssSample], None], logger: logging.Logger,
            heading: VehicleHeading | None = None,
            stats: ReceiverStats | None = None) -> ReceiverStats:
    """Run until the events end (the end of a capture, or the stop event): the stats."""
    stats = stats if stats is not None else ReceiverStats()
    windows = Windows(window_s=config.window_s, always=config.rules.macs,
                      forget_s=config.forget_s)
    tagger = _Tagger(config, heading, stats, logger)
    seq = 0

    def emit(closed: list[list[Reading]]) -> None:
        nonlocal seq
        for window in closed:
            for reading in window:
                sample = tagger.sample(reading, seq + 1)
                if sample is None:
                    continue
                seq += 1
                publish(sample)
                stats.published += 1
                stats.null += reading.rss_dbm is None

    for event in events:
        windows.start(event.t)  # windows start with the capture, whatever its first frame
        emit(windows.close_until(event.t))  # any frame, kept or not, tells the time
        if isinstance(event, Tick):
            continue
        stats.frames += 1
        heard = _read(event, config.rules)
        if isinstance(heard, Heard):
            stats.heard += 1
            emit(windows.add(heard))
            continue
        if not stats.dropped[heard]:
            logger.warning("dropped a frame at t=%.6f: %s (counted, further ones not logged)",
                           event.t, DROP_MEANING[heard])
        stats.dropped[heard] += 1
    emit([windows.flush()])
    stats.late = windows.late
    return stats


def _read(event: Captured, rules: FrameRules) -> Heard | Drop:
    try:
        return read_frame(event.packet, event.t, rules)
    except (AttributeError, TypeError, ValueError, IndexError, KeyError):
        return Drop.NOT_80211  # scapy left a layer half-dissected


class _Tagger:
    """A reading to the payload: heading and clock from the vehicle, or the fixed ones."""

    def __init__(self, config: ReceiverConfig, heading: VehicleHeading | None,
                 stats: ReceiverStats, logger: logging.Logger) -> None:
        self._config = config
        self._heading = heading
        self._stats = stats
        self._log = logger
        self._warned_at: float | None = None

    def sample(self, reading: Reading, seq: int) -> RssSample | None:
        c = self._config
        t, heading_deg = reading.t_end, c.heading_deg
        if self._heading is not None:
            tag = self._heading.now()
            if tag is None:
                self._untagged(self._heading)
                return None
            heading_deg = tag.heading_deg
            if c.vehicle_clock:
                t = tag.t
        return RssSample(t=t, seq=seq, rss_dbm=reading.rss_dbm,
                         frequency_hz=reading.frequency_hz or c.frequency_hz,
                         heading_deg=heading_deg, antenna=c.antenna, tx_id=reading.tx_id,
                         count=reading.count)

    def _untagged(self, heading: VehicleHeading) -> None:
        self._stats.untagged += 1
        now = time.monotonic()
        if self._warned_at is None or now - self._warned_at >= WARN_EVERY_S:
            self._warned_at = now
            self._log.warning("no current heading from %s: readings dropped until one comes "
                              "(%d so far): %s", heading.source, self._stats.untagged,
                              heading.waiting_hint())
