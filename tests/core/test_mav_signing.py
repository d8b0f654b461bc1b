"""MAVLink 2 signing (`sar_common.mav.signing`): our verifier against pymavlink's signer, and
the autopilot core's refusal counting and STATUSTEXT rate."""

from __future__ import annotations

from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2
from testkit import REPO

from fake_autopilot.config import AutopilotConfig
from fake_autopilot.core import Autopilot
from rf_world.mission import load_mission
from sar_common.mav.signing import (
    NEW_STREAM_WINDOW,
    Refusal,
    SigningKey,
    SigningKeyError,
    Verifier,
    timestamp_now,
)

KEY = SigningKey(bytes(range(32)))
NOW = 300_000_000_000     # a fixed local signing timestamp (10 us units since 2015)


def signer(key: SigningKey | None, *, ts: int = NOW, link_id: int = 0,
           src: tuple[int, int] = (1, 191)) -> mav2.MAVLink:
    mav = mav2.MAVLink(None, *src)
    if key is not None:
        mav.signing.secret_key = key.secret
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = ts
    return mav


def arm(mav: mav2.MAVLink) -> bytes:
    return bytes(mav2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav))


def verifier() -> Verifier:
    return Verifier(KEY, clock=lambda: NOW)


def test_pymavlink_signed_frames_pass_once() -> None:
    v, mav = verifier(), signer(KEY)
    frames = [arm(mav) for _ in range(3)]      # pymavlink advances the timestamp per frame
    assert [v.check(f) for f in frames] == [None, None, None]
    assert [v.check(f) for f in frames] == [Refusal.REPLAY] * 3   # the same frames again


def test_unsigned_wrong_key_and_altered_frames_are_refused() -> None:
    v = verifier()
    assert v.check(arm(signer(None))) == Refusal.UNSIGNED
    assert v.check(arm(signer(SigningKey(bytes(32))))) == Refusal.BAD_SIGNATURE
    frame = bytearray(arm(signer(KEY)))
    frame[14] ^= 0x40                          # a payload byte (param1): not what was signed
    assert v.check(bytes(frame)) == Refusal.BAD_SIGNATURE
    assert v.check(b"") == Refusal.UNSIGNED


def test_old_timestamps_are_replays() -> None:
    v = verifier()
    assert v.check(arm(signer(KEY, ts=NOW))) is None
    assert v.check(arm(signer(KEY, ts=NOW - 1))) == Refusal.REPLAY       # older on the stream
    # A new stream (other link id) more than a minute old: the specification's window.
    assert v.check(arm(signer(KEY, ts=NOW - NEW_STREAM_WINDOW - 1, link_id=5))) == Refusal.REPLAY
    assert v.check(arm(signer(KEY, ts=NOW - NEW_STREAM_WINDOW + 100, link_id=6))) is None


def test_a_forged_future_timestamp_does_not_lock_the_stream() -> None:
    """pymavlink's own check stores the timestamp before comparing the signature; ours does
    not, so a forged frame far in the future cannot make the real sender's frames replays."""
    v = verifier()
    forged = arm(signer(SigningKey(bytes(32)), ts=NOW + 10**9))
    assert v.check(forged) == Refusal.BAD_SIGNATURE
    assert v.check(arm(signer(KEY, ts=NOW + 5))) is None


def test_key_file_forms_and_errors(tmp_path: Path) -> None:
    raw = KEY.write(tmp_path / "raw.key")
    assert raw.stat().st_mode & 0o077 == 0
    assert SigningKey.load(raw) == KEY
    hexfile = tmp_path / "hex.key"
    hexfile.write_text(KEY.secret.hex() + "\n")
    assert SigningKey.load(hexfile) == KEY
    short = tmp_path / "short.key"
    short.write_bytes(b"x" * 31)
    with pytest.raises(SigningKeyError, match="short.key.*32 raw bytes"):
        SigningKey.load(short)
    with pytest.raises(SigningKeyError, match="missing.key"):
        SigningKey.load(tmp_path / "missing.key")
    assert KEY.secret.hex() not in repr(KEY)


def test_timestamp_is_10us_since_2015() -> None:
    assert timestamp_now(lambda: 1420070400.0) == 0
    assert timestamp_now(lambda: 1420070401.0) == 100_000


def test_core_counts_refusals_and_reports_at_most_one_statustext_a_second() -> None:
    mission = load_mission(REPO / "missions" / "floorplan1.yaml")
    ap = Autopilot(mission, AutopilotConfig(signing_key=KEY))
    refused = {"unsigned": 0, "bad_signature": 0, "replay": 0}
    texts: list[tuple[float, str]] = []
    t = 100.0
    for i in range(300):                       # 3 s of refusals at 100 a second
        refused[("unsigned", "bad_signature", "replay")[i % 3]] += 1
        ap.note_signing(refused, t)
        texts += [(t, m.fields["text"]) for _, m in ap.out.drain() if m.name == "STATUSTEXT"]
        t += 0.01
    ap.note_signing(refused, t + 1.0)          # the trailing report once the second is over
    texts += [(t + 1.0, m.fields["text"]) for _, m in ap.out.drain()
              if m.name == "STATUSTEXT"]
    times = [w for w, _ in texts]
    assert 3 <= len(texts) <= 5
    assert all(b - a >= 1.0 - 1e-9 for a, b in zip(times, times[1:], strict=False))
    assert texts[-1][1] == "Sig refused 300: nosig 100 badsig 100 replay 100"
    assert ap.params["FAKE_SIG_REFUSED"] == 300 and ap.params["FAKE_SIG_REPLAY"] == 100
    ap.note_signing(refused, t + 5.0)          # nothing new: nothing said
    assert not ap.out.drain()
