"""The Zenoh payload parsers (`sar_common.zenoh`): every input either parses into a valid value
or raises `PayloadError`, never anything else (issue 17: huge integers, deep nesting)."""

from __future__ import annotations

import json
import math
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sar_common.zenoh import (
    MAX_PAYLOAD_BYTES,
    RSS_MAX_DBM,
    RSS_MIN_DBM,
    PayloadError,
    Pose,
    RssSample,
)

PARSERS = (Pose.from_json, RssSample.from_json)
GOOD_RSS = {"t": 1.0, "seq": 3, "rss_dbm": -50.0, "frequency_hz": 2.4e9, "heading_deg": 90.0,
            "antenna": "omni"}
GOOD_POSE = {"t": 1.0, "seq": 3, "x": 1.0, "y": 2.0, "z": 1.5, "heading_deg": 90.0}

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                 max_size=4),
    max_leaves=12)


def _check(parse, payload: bytes | str) -> None:  # type: ignore[no-untyped-def]
    """Parsing `payload` gives a value whose numbers are finite, or raises `PayloadError`."""
    try:
        value = parse(payload)
    except PayloadError as exc:
        assert exc.reason in ("too_large", "not_json", "malformed", "out_of_range")
        assert len(str(exc)) < 400, "a problem must stay short enough for a log line"
        return
    for name in ("t", "heading_deg"):
        assert math.isfinite(getattr(value, name))
    if isinstance(value, RssSample) and value.rss_dbm is not None:
        assert RSS_MIN_DBM <= value.rss_dbm <= RSS_MAX_DBM


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.binary(max_size=300))
def test_any_bytes_parse_or_raise_payload_error(payload: bytes) -> None:
    for parse in PARSERS:
        _check(parse, payload)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(field=st.sampled_from(sorted(GOOD_RSS)), value=json_values)
def test_any_field_value_parses_or_raises_payload_error(field: str, value: object) -> None:
    for parse, good in ((RssSample.from_json, GOOD_RSS), (Pose.from_json, GOOD_POSE)):
        _check(parse, json.dumps({**good, field: value}))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_rss_outside_the_physical_range_is_out_of_range(rss: float) -> None:
    payload = json.dumps({**GOOD_RSS, "rss_dbm": rss})
    if RSS_MIN_DBM <= rss <= RSS_MAX_DBM:
        assert RssSample.from_json(payload).rss_dbm == rss
    else:
        with pytest.raises(PayloadError) as info:
            RssSample.from_json(payload)
        assert info.value.reason == "out_of_range"


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.builds(RssSample, t=st.floats(0, 1e6), seq=st.integers(0, 2**63 - 1),
                 rss_dbm=st.none() | st.floats(RSS_MIN_DBM, RSS_MAX_DBM),
                 frequency_hz=st.floats(1e6, 1e11), heading_deg=st.floats(0, 360),
                 antenna=st.sampled_from(["omni", "directional"])))
def test_every_valid_sample_round_trips(sample: RssSample) -> None:
    assert RssSample.from_json(sample.to_json()) == sample


@pytest.mark.parametrize(("payload", "reason"), [
    # The attacks of issue 17; each escaped PayloadError before.
    (json.dumps({**GOOD_RSS, "rss_dbm": None}).replace("null", "9" * 400), "malformed"),
    (json.dumps({**GOOD_RSS, "seq": 0}).replace(": 0,", ": " + "9" * 400 + ","),
     "out_of_range"),
    ('{"t": ' + "9" * 4095 + "}", "too_large"),
    ("[" * 100_000 + "]" * 100_000, "too_large"),
    ("[" * 2000 + "]" * 2000, "too_large"),  # nesting within the size cap: refused unparsed
    ('{"t": [[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]}', "too_large"),
    (json.dumps({**GOOD_RSS, "rss_dbm": 1e308}), "out_of_range"),
    (json.dumps({**GOOD_RSS, "rss_dbm": -1e308}), "out_of_range"),
    (json.dumps({**GOOD_RSS, "rss_dbm": 300.0}), "out_of_range"),
    (json.dumps({**GOOD_RSS, "rss_dbm": 1e9}), "out_of_range"),
    (json.dumps({**GOOD_RSS, "seq": -1}), "out_of_range"),
    (b"\xff" * 9, "not_json"),
])
def test_issue_17_payloads_are_payload_errors(payload: str | bytes, reason: str) -> None:
    with pytest.raises(PayloadError) as info:
        RssSample.from_json(payload)
    assert info.value.reason == reason, info.value


def test_an_integer_of_too_many_digits_is_not_json() -> None:
    """Python refuses to convert more than `sys.get_int_max_str_digits()` digits (ValueError);
    the default 4300 lies above the size cap, so lower it to reach that path."""
    before = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(1000)
    try:
        with pytest.raises(PayloadError) as info:
            RssSample.from_json('{"t": ' + "9" * 1001 + "}")
    finally:
        sys.set_int_max_str_digits(before)
    assert info.value.reason == "not_json" and "ValueError" in info.value.problem


def test_nesting_within_the_bracket_cap_still_never_escapes(monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    """With the bracket cap lifted, nesting the decoder cannot follow is a RecursionError
    inside it, still a PayloadError."""
    import sar_common.zenoh as z

    monkeypatch.setattr(z, "MAX_BRACKETS", 10**9)
    with pytest.raises(PayloadError) as info:
        RssSample.from_json("[" * 2000 + "]" * 2000)
    assert info.value.reason == "not_json" and "RecursionError" in info.value.problem


def test_the_size_cap_is_checked_before_parsing() -> None:
    padded = json.dumps(GOOD_RSS) + " " * MAX_PAYLOAD_BYTES
    with pytest.raises(PayloadError, match="limit") as info:
        RssSample.from_json(padded)
    assert info.value.reason == "too_large"
    assert RssSample.from_json(json.dumps(GOOD_RSS)).rss_dbm == -50.0


def test_a_pose_far_outside_any_building_is_out_of_range() -> None:
    with pytest.raises(PayloadError) as info:
        Pose.from_json(json.dumps({**GOOD_POSE, "x": 1e30}))
    assert info.value.reason == "out_of_range"
    assert Pose.from_json(json.dumps(GOOD_POSE)).x == 1.0
