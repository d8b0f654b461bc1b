"""Frames on air: which of several phones' frames the drone's receiver decodes (issue 18).

Pure numpy functions of (phones, times, received powers, rng, parameters); `rf-world serve` is
the shell. The model, and where its figures come from:

- Arrivals. Each phone sends frames of `airtime_s` at random times, unslotted, with no carrier
  sense between phones (phones buried in rubble are mostly hidden from each other: the
  pessimistic case). A phone never overlaps its own frames: the gap from one frame's start to
  the next is `airtime_s` plus an exponential wait, with the wait's rate chosen so that the
  mean is `frames_per_s` (`wait_rate_per_s`). At low duty cycle this is Poisson (ALOHA).
- Channel. Phones on the same carrier (`frequency_hz`) interfere; other carriers do not.
- Capture. A frame is decoded when its SINR, its received power over the summed power of every
  other phone's frame on its channel that overlaps it in time (any part of it: partial overlap
  counts in full) plus the noise floor, reaches `CAPTURE_THRESHOLD_DB`, 10 dB: the frame-body
  capture threshold of 802.11 measurements and simulators (ns-2's `CPThresh_` default; Lee et
  al., "An experimental study on the capture effect in 802.11a networks", ACM WiNTECH 2007;
  Ryu et al., "Revamping the IEEE 802.11a PHY simulation models", ACM MSWiM 2008, who use
  4-5 dB for preamble capture and 10 dB for the frame body). Summing the interferers is the
  cumulative-interference capture model (Zorzi and Rao, IEEE Trans. Veh. Tech. 43(3), 1994).
  With equal powers and any threshold above 0 dB, an overlap destroys both frames: unslotted
  ALOHA, whose loss is 1 - exp(-2 G) at offered load G (Abramson 1970).
- Noise. The floor sits `CAPTURE_THRESHOLD_DB` below the receiver's sensitivity, so that a frame
  alone decodes exactly when it reaches the sensitivity: today's rule (DESIGN section 4).
- Power. A frame's received power is its phone's local mean at the pose of the step in which it
  starts, times a fading draw of its own (the mission's `radio.fading`); what the receiver
  reports for a decoded frame adds the mission's measurement noise (`radio.noise_db`), as
  `rf_world.radio.stochastic.sample_rss_dbm` does for one reading.

A step covers the sim time (t_prev, t]; the frames decided in it are those that end in it (all
their interferers have started by then); frames still on air carry over in `AirState`.

The module sits beside `radio/`, not in it: the radio package's source is the map cache's key
(`MODEL_VERSION`), and frames do not change a map.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rf_world.mission import Mission
from rf_world.radio.stochastic import FadingKind, fading_power_gain

__all__ = ["CAPTURE_THRESHOLD_DB", "COLLIDED", "DECODED", "MAX_STEP_S", "WEAK", "AirParams",
           "AirState",
           "Phone", "StepFrames", "advance", "decode", "phones_of", "start_air",
           "wait_rate_per_s"]

CAPTURE_THRESHOLD_DB = 10.0
DECODED, COLLIDED, WEAK = 0, 1, 2  # a frame's outcome; WEAK: below the noise floor alone
MAX_STEP_S = 10.0  # a longer step (poses stopped for a while) restarts the air: bounded work


@dataclass(frozen=True)
class Phone:
    """One transmitter: its id, channel (carrier, Hz) and traffic (frames/s, s per frame)."""

    id: str
    channel_hz: float
    frames_per_s: float
    airtime_s: float


def phones_of(mission: Mission) -> tuple[Phone, ...]:
    """The mission's victims as transmitters, in order, with their ids (`Mission.victim_ids`)."""
    return tuple(Phone(id=i, channel_hz=float(v.frequency_hz),
                       frames_per_s=float(v.frames.frames_per_s),
                       airtime_s=float(v.frames.airtime_s))
                 for i, v in zip(mission.victim_ids(), mission.victims, strict=True))


def wait_rate_per_s(phone: Phone) -> float:
    """Rate of the exponential wait after each frame that makes the mean rate frames_per_s:
    1 / frames_per_s = airtime_s + 1 / rate."""
    duty = phone.frames_per_s * phone.airtime_s
    if not 0.0 < duty < 1.0:
        raise ValueError(f"{phone.id}: frames_per_s x airtime_s must be in (0, 1), got {duty:g}")
    return phone.frames_per_s / (1.0 - duty)


@dataclass(frozen=True)
class AirParams:
    """Receiver and channel parameters of the frame model (dB, dBm)."""

    noise_dbm: float
    capture_db: float = CAPTURE_THRESHOLD_DB
    fading: FadingKind = "none"
    rician_k_db: float = 6.0
    measurement_noise_db: float = 0.0

    @classmethod
    def of(cls, mission: Mission, *, capture_db: float = CAPTURE_THRESHOLD_DB) -> AirParams:
        """The mission's receiver: noise floor `capture_db` below its sensitivity."""
        r = mission.radio
        return cls(noise_dbm=mission.uav.receiver.sensitivity_dbm - capture_db,
                   capture_db=capture_db, fading=r.fading, rician_k_db=r.rician_k_db,
                   measurement_noise_db=r.noise_db)


@dataclass(frozen=True)
class AirState:
    """What is on air at the end of a step: each phone's next frame start (s) and the frames
    that may still matter (on air, or overlapping one that is)."""

    t_s: float
    next_start_s: NDArray[np.float64]   # [P]
    start_s: NDArray[np.float64]        # [F]
    source: NDArray[np.int64]           # [F] phone index
    power_dbm: NDArray[np.float64]      # [F] received power (faded)
    rss_dbm: NDArray[np.float64]        # [F] what the receiver reports when it decodes it
    decided: NDArray[np.bool_]          # [F]


@dataclass(frozen=True)
class StepFrames:
    """Per phone, what one step decided: frames ended, decoded, lost to collisions, too weak,
    and the reported RSS of the last decoded frame (NaN when none was)."""

    ids: tuple[str, ...]
    sent: NDArray[np.int64]
    decoded: NDArray[np.int64]
    collided: NDArray[np.int64]
    weak: NDArray[np.int64]
    last_rss_dbm: NDArray[np.float64]

    def readings(self) -> dict[str, float | None]:
        """Per id, the reading of this step: the last decoded frame's RSS, None if not heard."""
        return {i: (None if math.isnan(v) else float(v))
                for i, v in zip(self.ids, self.last_rss_dbm, strict=True)}


def start_air(phones: Sequence[Phone], t0_s: float, rng: np.random.Generator) -> AirState:
    """Nothing on air at `t0_s`; each phone's first frame after an exponential wait."""
    rates = np.array([wait_rate_per_s(p) for p in phones])
    return AirState(t_s=float(t0_s), next_start_s=t0_s + rng.exponential(1.0 / rates),
                    start_s=np.zeros(0), source=np.zeros(0, dtype=np.int64),
                    power_dbm=np.zeros(0), rss_dbm=np.zeros(0),
                    decided=np.zeros(0, dtype=bool))


def advance(state: AirState, phones: Sequence[Phone], t_s: float, mean_dbm: Sequence[float],
            rng: np.random.Generator, params: AirParams) -> tuple[AirState, StepFrames]:
    """The step (state.t_s, t_s]: draw the frames that start in it at received local means
    `mean_dbm` (one per phone, dBm, at this step's pose), decide those that end in it.

    Time going backwards (a restarted autopilot), or a gap over `MAX_STEP_S`, restarts the air
    (nothing carried over, nothing decided) at `t_s`.
    """
    n = len(phones)
    if t_s < state.t_s or t_s - state.t_s > MAX_STEP_S:
        state = start_air(phones, t_s, rng)
    airtime = np.array([p.airtime_s for p in phones])
    rates = np.array([wait_rate_per_s(p) for p in phones])
    next_start = state.next_start_s.copy()
    starts: list[NDArray[np.float64]] = []
    sources: list[NDArray[np.int64]] = []
    for k in range(n):
        mine: list[float] = []
        t = float(next_start[k])
        while t <= t_s:
            mine.append(t)
            t += airtime[k] + float(rng.exponential(1.0 / rates[k]))
        next_start[k] = t
        starts.append(np.array(mine))
        sources.append(np.full(len(mine), k, dtype=np.int64))
    new_start = np.concatenate([np.zeros(0), *starts])
    new_source = np.concatenate([np.zeros(0, dtype=np.int64), *sources])
    order = np.argsort(new_start, kind="stable")
    new_start, new_source = new_start[order], new_source[order]
    gain = fading_power_gain(params.fading, len(new_start), rng, rician_k_db=params.rician_k_db)
    new_power = np.asarray(mean_dbm, dtype=float)[new_source] + 10.0 * np.log10(gain)
    new_rss = new_power.copy()
    if params.measurement_noise_db > 0:
        new_rss = new_rss + rng.normal(0.0, params.measurement_noise_db, len(new_rss))
    start = np.concatenate([state.start_s, new_start])
    source = np.concatenate([state.source, new_source])
    power = np.concatenate([state.power_dbm, new_power])
    rss = np.concatenate([state.rss_dbm, new_rss])
    decided = np.concatenate([state.decided, np.zeros(len(new_start), dtype=bool)])
    end = start + airtime[source]
    due = ~decided & (end <= t_s)
    channel = np.array([p.channel_hz for p in phones])[source]
    outcome = decode(start, end, source, channel, power, due,
                     noise_dbm=params.noise_dbm, capture_db=params.capture_db)
    idx = np.flatnonzero(due)
    src = source[idx]
    counts = [np.bincount(src[outcome == o], minlength=n).astype(np.int64)
              for o in (DECODED, COLLIDED, WEAK)]
    last = np.full(n, np.nan)
    heard = idx[outcome == DECODED]
    for j in heard[np.argsort(end[heard], kind="stable")]:
        last[source[j]] = rss[j]
    decided = decided | due
    keep = end > t_s - float(airtime.max(initial=0.0))
    new_state = AirState(t_s=float(t_s), next_start_s=next_start, start_s=start[keep],
                         source=source[keep], power_dbm=power[keep], rss_dbm=rss[keep],
                         decided=decided[keep])
    step = StepFrames(ids=tuple(p.id for p in phones),
                      sent=np.bincount(src, minlength=n).astype(np.int64),
                      decoded=counts[0], collided=counts[1], weak=counts[2], last_rss_dbm=last)
    return new_state, step


def decode(start_s: NDArray[np.float64], end_s: NDArray[np.float64], source: NDArray[np.int64],
           channel_hz: NDArray[np.float64], power_dbm: NDArray[np.float64],
           which: NDArray[np.bool_], *, noise_dbm: float,
           capture_db: float = CAPTURE_THRESHOLD_DB) -> NDArray[np.int8]:
    """Outcome (`DECODED`, `COLLIDED`, `WEAK`) of each frame selected by `which`, in order.

    Interferers of a frame: every frame of another phone on the same channel whose time on
    air overlaps it at all, their powers summed. WEAK: it fails against the noise alone.
    """
    idx = np.flatnonzero(which)
    out = np.empty(len(idx), dtype=np.int8)
    if not len(idx):
        return out
    order = np.argsort(start_s, kind="stable")
    s_sorted = start_s[order]
    longest = float((end_s - start_s).max())
    mw = 10.0 ** (power_dbm / 10.0)
    noise_mw = 10.0 ** (noise_dbm / 10.0)
    ratio = 10.0 ** (capture_db / 10.0)
    lo = np.searchsorted(s_sorted, start_s[idx] - longest, side="left")
    hi = np.searchsorted(s_sorted, end_s[idx], side="left")
    for n, i in enumerate(idx):
        if mw[i] < ratio * noise_mw:
            out[n] = WEAK
            continue
        near = order[lo[n]:hi[n]]
        hits = near[(end_s[near] > start_s[i]) & (source[near] != source[i])
                    & (channel_hz[near] == channel_hz[i])]
        interference = float(mw[hits].sum())
        out[n] = DECODED if mw[i] >= ratio * (noise_mw + interference) else COLLIDED
    return out
