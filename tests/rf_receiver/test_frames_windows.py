"""The pure core: which frames count (frames.read_frame) and the per-window median and count
(windows.Windows), on frames built with scapy."""

from __future__ import annotations

import pytest
from radiotap_captures import AP, PHONES, Frame, frame_bytes

from rf_receiver.config import FrameRules, normalise_mac
from rf_receiver.frames import Drop, Heard, read_frame
from rf_receiver.sources import dissect
from rf_receiver.windows import Reading, Windows


def heard(f: Frame, rules: FrameRules | None = None) -> Heard | Drop:
    return read_frame(dissect(frame_bytes(f)), f.t, rules or FrameRules())


def test_a_phones_frames_count_others_are_named_drops() -> None:
    assert heard(Frame(1.0, PHONES[0], -61)) == Heard(1.0, PHONES[0], -61.0, 2.437e9)
    assert heard(Frame(1.0, PHONES[1], -70, "data", channel_mhz=5180)) == \
        Heard(1.0, PHONES[1], -70.0, 5.18e9)
    assert heard(Frame(0, AP, -30, "beacon")) is Drop.NOT_A_STATION
    assert heard(Frame(0, AP, -30, "ack")) is Drop.NOT_A_STATION
    assert heard(Frame(0, PHONES[0], -30, "nopower")) is Drop.NO_POWER
    assert heard(Frame(0, PHONES[0], -30, "badfcs")) is Drop.BAD_FCS
    assert heard(Frame(0, PHONES[0], -30, "garbage")) is Drop.NOT_80211


def test_filters_antenna_and_calibration() -> None:
    f = Frame(2.0, PHONES[0], -60, antenna=1)
    assert heard(f, FrameRules(macs=frozenset({PHONES[1]}))) is Drop.FILTERED
    assert heard(f, FrameRules(ignore=frozenset({PHONES[0]}))) is Drop.FILTERED
    assert heard(f, FrameRules(antenna=0)) is Drop.OTHER_ANTENNA
    assert heard(Frame(2.0, PHONES[0], -60), FrameRules(antenna=0)) is Drop.OTHER_ANTENNA
    got = heard(f, FrameRules(macs=frozenset({PHONES[0]}), antenna=1, offset_db=-2.5))
    assert isinstance(got, Heard) and got.dbm == -62.5
    assert normalise_mac("02-00-00-00-00-0A") == "02:00:00:00:00:0a"
    with pytest.raises(ValueError, match="not a MAC"):
        normalise_mac("02:00:00")
    with pytest.raises(ValueError, match="both kept and ignored"):
        FrameRules(macs=frozenset({AP}), ignore=frozenset({AP}))


def test_median_count_and_null_per_window() -> None:
    w = Windows(window_s=1.0, always=frozenset({PHONES[2]}), forget_s=2.0)
    a, b, c = PHONES
    closed = []
    for t, mac, dbm in [(0.0, a, -50), (0.2, a, -60), (0.9, a, -40), (0.5, b, -70),
                        (1.5, b, -71), (1.6, b, -73)]:
        closed += w.add(Heard(t, mac, dbm, None))
    # A silence: windows 1..4 close; a (last heard at 0.9) and b (1.6) are forgotten once
    # unheard for more than 2 s, c (on --mac) never is.
    closed += w.close_until(5.0)
    assert closed == [
        [Reading(1.0, a, -50.0, 3, None), Reading(1.0, b, -70.0, 1, None),
         Reading(1.0, c, None, 0, None)],
        [Reading(2.0, a, None, 0, None), Reading(2.0, b, -72.0, 2, None),
         Reading(2.0, c, None, 0, None)],
        [Reading(3.0, b, None, 0, None), Reading(3.0, c, None, 0, None)],
        [Reading(4.0, c, None, 0, None)],
        [Reading(5.0, c, None, 0, None)],
    ]
    late = w.add(Heard(4.5, a, -10, None))   # older than the open window [5, 6)
    assert late == [] and w.late == 1
    assert w.flush() == [Reading(6.0, c, None, 0, None)]


def test_window_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="window"):
        Windows(window_s=0.0)
    with pytest.raises(ValueError, match="forget_s"):
        Windows(window_s=2.0, forget_s=1.0)


def test_the_live_loop_dissects_datagrams_and_ticks_in_silence() -> None:
    """The live reader's loop on a socket pair standing in for the monitor interface's
    AF_PACKET socket (one frame per datagram, as the kernel hands them over)."""
    import socket
    import threading

    from rf_receiver.sources import Captured, Tick, _live

    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    stop = threading.Event()
    events = _live(ours, "wifi:test", stop)
    with theirs:
        assert isinstance(next(events), Tick)   # nothing yet: the clock still ticks
        for f in (Frame(0, PHONES[0], -58), Frame(0, PHONES[0], -58, "garbage")):
            theirs.send(frame_bytes(f))
        got = [e for e in (next(events), next(events)) if isinstance(e, Captured)]
    assert [read_frame(e.packet, e.t, FrameRules()) for e in got] == \
        [Heard(got[0].t, PHONES[0], -58.0, 2.437e9), Drop.NOT_80211]
    stop.set()
    assert list(events) == []
