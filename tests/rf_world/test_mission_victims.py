"""Missions with several victims: `victims:` beside `victim:`, ids, traffic, unchanged hashes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from rf_support import MISSIONS, small_mission

from rf_world.errors import MissionError
from rf_world.mission import DEFAULT_TRAFFIC, Mission, Victim, load_mission, parse_mission
from rf_world.victim_flags import parse_victim_spec, victim_argv, with_victim_flags

# What every one-victim mission's canonical victim holds: the keys of before issue 18.
TODAY_VICTIM_KEYS = {"position", "height_m", "tx_power_dbm", "frequency_hz", "antenna"}


def raw(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(small_mission().canonical_json())
    data.update(changes)
    return data


def two_phones() -> dict[str, Any]:
    data = raw()
    del data["victim"]
    data["victims"] = [{"id": "aa:bb:cc:dd:ee:01", "position": [14, 11]},
                       {"position": [5, 12], "tx_power_dbm": 15,
                        "traffic": {"frames_per_s": 8, "airtime_s": 4e-4}}]
    return data


def load(tmp_path: Path, data: dict[str, Any]) -> Mission:
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return load_mission(path)


def test_a_list_of_victims(tmp_path: Path) -> None:
    m = load(tmp_path, two_phones())
    assert [v.id for v in m.victims] == ["aa:bb:cc:dd:ee:01", "phone-2"]  # default phone-<n>
    assert isinstance(m.victims, tuple) and isinstance(m.victim, Victim)
    assert m.victim is m.victims[0] and m.victim_xy() == (14.0, 11.0)
    assert m.victims[1].tx_power_dbm == 15 and m.victims[1].frames.frames_per_s == 8
    assert m.victims[0].frames == DEFAULT_TRAFFIC and not m.one_victim_form
    # The canonical form is the list, defaults filled in, and parses back to the same hash.
    d = json.loads(m.canonical_json())
    assert "victim" not in d and d["victims"][0]["traffic"] == DEFAULT_TRAFFIC.model_dump()
    assert parse_mission(m.model_dump(by_alias=True), source="<dump>").sha256 == m.sha256


def test_one_victim_keeps_its_canonical_form_and_hash(tmp_path: Path) -> None:
    for path in sorted(MISSIONS.glob("*.yaml")):
        m = load_mission(path)
        d = json.loads(m.canonical_json())
        assert "victims" not in d and set(d["victim"]) <= TODAY_VICTIM_KEYS, path
        assert m.victims == (m.victim,) and m.one_victim_form
    # Pinned: policy files and caches are keyed by these (they must not move with issue 18).
    assert load_mission(MISSIONS / "floorplan1.yaml").sha256 == \
        "8a35e5fdeea38ef5dbef930697dd7b453de0f639c64aac31e8249d0efa36d5c5"
    assert load_mission(MISSIONS / "floorplan2.yaml").sha256 == \
        "3d5fdb7a744b9676f8e9ee5c0059895bf0f66c1353500c43045d9705f9e21642"
    # The same victim with an id is another mission (it is heard as frames).
    m = small_mission()
    named = m.with_changes(victim={"id": "phone-1"})
    assert named.sha256 != m.sha256 and not named.one_victim_form
    # A one-entry list without an id is named phone-1.
    data = raw()
    data["victims"] = [data.pop("victim")]
    assert load(tmp_path, data).sha256 == named.sha256


def test_single_victim_is_todays_mission_of_that_phone(tmp_path: Path) -> None:
    m = load(tmp_path, two_phones())
    alone = m.single_victim(1)
    assert alone.one_victim_form and alone.victim_xy() == (5.0, 12.0)
    assert alone.victim.tx_power_dbm == 15 and alone.victim.traffic is None
    assert alone.sha256 == small_mission().with_changes(
        victim={"position": (5.0, 12.0), "tx_power_dbm": 15.0}).sha256
    # with_changes(victim=...) reaches the first of a list.
    moved = m.with_changes(victim={"frequency_hz": 5e9})
    assert moved.victims[0].frequency_hz == 5e9 and moved.victims[1].frequency_hz == 2.4e9
    assert moved.victim_ids() == m.victim_ids()


def test_positions_redacted_for_the_flight(tmp_path: Path) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(two_phones()), encoding="utf-8")
    m = load_mission(path, redact_positions=True)
    assert [v.position for v in m.victims] == [None, None]
    assert m.victim_ids() == ("aa:bb:cc:dd:ee:01", "phone-2")
    assert load_mission(MISSIONS / "floorplan1.yaml", redact_positions=True).victim.position \
        is None


def mutate(f: Any) -> dict[str, Any]:
    data = two_phones()
    f(data)
    return data


@pytest.mark.parametrize(("data", "key", "needle"), [
    (mutate(lambda d: d["victims"][1].update(id="aa:bb:cc:dd:ee:01")), "victims[1].id",
     "duplicate id"),
    (mutate(lambda d: d["victims"][1].update(id="has space")), "victims[1].id", "pattern"),
    (mutate(lambda d: d["victims"][1].update(id="a@b")), "victims[1].id", "pattern"),
    (mutate(lambda d: d["victims"][1].update(tx_power=3)), "victims[1].tx_power", "unknown key"),
    (mutate(lambda d: d["victims"][1].update(position=[30, 3])), "victims[1].position",
     "outside the plan"),
    (mutate(lambda d: d["victims"][0].update(height_m=9)), "victims[0].height_m",
     "below the ceiling"),
    (mutate(lambda d: d["victims"][1]["traffic"].update(frames_per_s=0)),
     "victims[1].traffic.frames_per_s", "greater than 0"),
    (mutate(lambda d: d["victims"][1]["traffic"].update(frames_per_s=1000, airtime_s=2e-3)),
     "victims[1].traffic", "below 1"),
    (mutate(lambda d: d["victims"][1]["traffic"].update(rate=3)),
     "victims[1].traffic.rate", "unknown key"),
    (mutate(lambda d: d.update(victims=[])), "victims", "non-empty list"),
    (mutate(lambda d: d.update(victims={"id": "x"})), "victims", "non-empty list"),
    (mutate(lambda d: d.update(victim={"position": [3, 3]})), "victims", "not both"),
    (raw(victim={"position": [14, 11], "traffic": {"frames_per_s": -1}}),
     "victim.traffic.frames_per_s", "greater than 0"),
])
def test_bad_victims_name_the_key(tmp_path: Path, data: dict[str, Any], key: str,
                                  needle: str) -> None:
    with pytest.raises(MissionError) as info:
        load(tmp_path, data)
    assert info.value.key == key and needle in str(info.value), str(info.value)
    assert str(tmp_path / "m.yaml") in str(info.value)


def test_victim_flags_place_the_truth() -> None:
    m = small_mission()
    assert with_victim_flags(m, ["3,4"]).victims[0].position == (3.0, 4.0)
    assert with_victim_flags(m, ["3,4"]).one_victim_form        # today's one victim, moved
    three = with_victim_flags(m, ["mac-a@3,4", "5,6", "phone-9@7,8"])
    assert three.victim_ids() == ("mac-a", "phone-2", "phone-9")
    assert [v.position for v in three.victims] == [(3.0, 4.0), (5.0, 6.0), (7.0, 8.0)]
    assert all(v.tx_power_dbm == m.victim.tx_power_dbm for v in three.victims)
    # The mission's own ids and radios are kept, in order.
    back = with_victim_flags(three, ["1,1", "2,2"])
    assert back.victim_ids() == ("mac-a", "phone-2")
    assert parse_victim_spec("aa:bb:cc:dd:ee:ff@1.5,2") == ("aa:bb:cc:dd:ee:ff", (1.5, 2.0))


@pytest.mark.parametrize(("flags", "needle"), [
    (["a@3,4", "a@5,6"], "--victim a@5,6: duplicate id"),
    (["3,4", "-5,5"], "--victim -5,5: outside the plan"),
    (["3,4", "x y@5,5"], "--victim x y@5,5: String should match pattern"),
    (["@5,5"], "--victim @5,5: empty id"),
    (["a@5"], "--victim: expected X,Y or ID@X,Y"),
])
def test_bad_victim_flags_name_the_flag(flags: list[str], needle: str) -> None:
    with pytest.raises(ValueError, match="--victim") as info:
        with_victim_flags(small_mission(), flags)
    assert needle in str(info.value), str(info.value)


def test_a_negative_victim_is_a_value_not_a_flag() -> None:
    assert victim_argv(["m.yaml", "--victim", "-5,5", "--victim", "a@-1,2", "--victim",
                        "-x@3,4", "--uav", "u"]) == \
        ["m.yaml", "--victim=-5,5", "--victim", "a@-1,2", "--victim=-x@3,4", "--uav", "u"]
    assert victim_argv(["--victim", "--uav", "u"]) == ["--victim", "--uav", "u"]
