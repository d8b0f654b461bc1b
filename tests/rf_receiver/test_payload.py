"""The RSS payload's optional `tx_id` and `count`: rf-world's samples stay as they were, a
payload without them parses as before, a real receiver's round-trips, bad values are refused."""

from __future__ import annotations

import json

import pytest

from sar_common.zenoh import PayloadError, RssSample

BASE = {"t": 1.5, "seq": 3, "rss_dbm": -61.0, "frequency_hz": 2.437e9, "heading_deg": 90.0,
        "antenna": "omni"}


def test_without_the_optional_fields_nothing_changes() -> None:
    s = RssSample(**BASE)  # type: ignore[arg-type]
    assert json.loads(s.to_json()) == BASE   # rf-world's payload, byte for byte the same keys
    parsed = RssSample.from_json(json.dumps(BASE))
    assert parsed == s and parsed.tx_id is None and parsed.count is None


def test_a_real_receivers_sample_round_trips() -> None:
    s = RssSample(**BASE, tx_id="02:00:00:00:00:01", count=7)  # type: ignore[arg-type]
    assert json.loads(s.to_json()) == {**BASE, "tx_id": "02:00:00:00:00:01", "count": 7}
    assert RssSample.from_json(s.to_json()) == s
    null = RssSample.from_json(json.dumps({**BASE, "rss_dbm": None, "tx_id": "a", "count": 0}))
    assert (null.rss_dbm, null.count) == (None, 0)


@pytest.mark.parametrize(("extra", "field"), [
    ({"tx_id": 5}, "tx_id"), ({"tx_id": ""}, "tx_id"), ({"tx_id": "x" * 65}, "tx_id"),
    ({"count": -1}, "count"), ({"count": 1.5}, "count"), ({"count": True}, "count"),
])
def test_bad_optional_fields_are_refused(extra: dict[str, object], field: str) -> None:
    with pytest.raises(PayloadError, match=field):
        RssSample.from_json(json.dumps({**BASE, **extra}))
