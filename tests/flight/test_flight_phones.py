"""Several phones in the flight (issue 18): a step's readings per transmitter id, the searcher
the flight wraps, what a searcher that keeps no belief per phone is told.

Differential: `companion fly` wraps every belief searcher in a `MultiSearcher`; over the one
phone of a receiver without ids it must decide exactly as the searcher itself, so today's
one-victim flights are unchanged (the same searches, seeded, step for step).
"""

from __future__ import annotations

import asyncio
import json
import logging
import uuid

import numpy as np
import pytest
import zenoh
from flight_support import FP2
from testkit import free_port, wait_until_async

from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.evaluation.victims import run_search
from companion.flight.flyer import build_searcher
from companion.flight.rss import RssInput
from companion.flight.rss_phones import PhoneReadings, StepView
from companion.search.multi import MultiSearcher
from companion.search.plan import KnownPlan
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import load_mission
from sar_common.zenoh import RssSample, rss_key, zenoh_config


@pytest.mark.parametrize("kind", ["descent", "sa_infotaxis"])
def test_wrapped_searcher_decides_as_the_searcher_alone(kind: str) -> None:
    flown = build_searcher(kind, FP2, policy=None)
    wrapped = flown.searcher
    assert isinstance(wrapped, MultiSearcher)
    alone = wrapped.prototype
    mission = load_mission(FP2)
    plan = KnownPlan.of(mission)
    draw = WorldDraw(sigma_db=4.0, fading="rician", noise_db=2.0)
    geometry = FloorPlanGeometry(mission.floorplan)
    paths = {}
    for victim in [(55.0, 38.0), (10.0, 35.0)]:
        truth = TruthWorld(mission=mission, victim_xy=victim, world_seed=3, draw=draw, plan=plan)
        runs = [run_search(s, truth, method=kind, victim=0, search_rng=np.random.default_rng(1),
                           world_rng=np.random.default_rng(2), geometry=geometry,
                           max_steps=150)
                for s in (alone, wrapped)]
        assert runs[0].cells == runs[1].cells
        assert runs[0].outcome == runs[1].outcome
        paths[victim] = runs[0].cells
    assert paths[(55.0, 38.0)] != paths[(10.0, 35.0)]  # the comparison could have failed


def test_step_readings_are_the_last_heard_per_id() -> None:
    phones = PhoneReadings()
    assert not phones.tagged
    for t, tx, z in [(1.0, "a", None), (1.0, "b", -60.0), (1.1, "a", -70.0), (1.1, "b", None),
                     (1.2, "a", -72.0), (1.2, "b", None)]:
        phones.add(tx, z, t)
    assert phones.tagged and phones.ids == ("a", "b") and phones.heard == ["b", "a"]
    assert phones.complete(1.2) and not phones.complete(1.3)
    assert phones.take() == (("a", -72.0), ("b", -60.0))
    phones.add("a", None, 1.3)  # the next step: b not heard at all, a only as null
    assert phones.take() == (("a", None), ("b", None))


def test_a_searcher_without_beliefs_follows_one_id_only() -> None:
    view = StepView(multi=False)
    first = view.view(5, 0.0, -50.0, False, (("a", None), ("b", -61.0)))
    assert first.followed_now == "b" and first.obs.rss_dbm == -61.0 and first.obs.readings == ()
    later = view.view(6, 0.0, -40.0, False, (("a", -30.0), ("b", None)))
    # a's stronger reading is never given to a searcher following b: b was not heard
    assert later.followed_now is None and later.obs.rss_dbm is None
    untagged = StepView(multi=False).view(6, 45.0, -44.0, True, None)
    assert untagged.obs.rss_dbm == -44.0 and untagged.obs.blocked and untagged.followed_now is None
    multi = StepView(multi=True).view(6, 0.0, None, False, (("a", -30.0), ("b", None)))
    assert multi.obs.readings == (("a", -30.0), ("b", None)) and multi.rss_dbm == -30.0


def tagged(seq: int, tx_id: object, rss: float | None, t: float) -> bytes:
    d = json.loads(RssSample(t=t, seq=seq, rss_dbm=rss, frequency_hz=2.4e9, heading_deg=0.0,
                             antenna="omni").to_json())
    return json.dumps({**d, "tx_id": tx_id}).encode()


async def test_tagged_samples_at_the_wire_per_id_and_bounded() -> None:
    """Over Zenoh loopback: per id the step's last reading with a signal; a tx_id outside the
    charset is malformed; a flood of made-up ids follows at most `max_ids` of them (the rest
    dropped and counted, `too_many_ids`) and the step's readings stay bounded."""
    port = free_port()
    key = rss_key(f"t{uuid.uuid4().hex[:6]}")
    sub = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
    pub_session = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    rss = RssInput(sub, key, loop=asyncio.get_running_loop(), logger=logging.getLogger("t"),
                   max_ids=4)
    rss.start()
    try:
        pub = pub_session.declare_publisher(key)
        await wait_until_async(lambda: pub.matching_status.matching, 10, "the subscriber")
        seq = 0
        for t, batch in ((1.0, (("a", -60.0), ("b", None))), (1.1, (("a", None), ("b", -70.0))),
                         (1.2, (("a", None), ("b", None)))):
            for tx, z in batch:
                seq += 1
                pub.put(tagged(seq, tx, z, t))
        for bad in ("", "x" * 65, "a b", "<script>", 7):
            seq += 1
            pub.put(tagged(seq, bad, -50.0, 1.2))
        await wait_until_async(lambda: rss.received == 6 and rss.dropped == 5, 5, "the samples")
        assert rss.drops.by_reason == {"malformed": 5}
        assert rss.phones.take() == (("a", -60.0), ("b", -70.0))
        assert rss.phones.take() == (("a", None), ("b", None))  # a new step: nothing heard
        for i in range(200):  # made-up ids: two more are followed (4 at most), none beyond
            seq += 1
            pub.put(tagged(seq, f"fake-{i}", -40.0, 1.3))
        await wait_until_async(lambda: rss.received + rss.dropped == 211, 5, "the flood")
        assert rss.phones.ids == ("a", "b", "fake-0", "fake-1")
        assert rss.drops.by_reason["too_many_ids"] == 198
        assert len(rss.phones.take()) == 4
        seq += 1
        pub.put(RssSample(t=1.4, seq=seq, rss_dbm=-55.0, frequency_hz=2.4e9, heading_deg=0.0,
                          antenna="omni").to_json())  # without an id: read as before
        await wait_until_async(lambda: rss.received == 9, 5, "the untagged sample")
        assert rss.latest is not None and rss.latest.sample.tx_id is None
        assert len(rss.phones.take()) == 4
    finally:
        rss.close()
        pub_session.close()
        sub.close()


def test_the_ground_shows_each_phone_found_by_its_id() -> None:
    from companion.ground.view import GroundView

    view = GroundView(found_radius_m=2.0)
    for eid, (tx, x) in enumerate((("phone-1", 10.0), ("02:00:00:00:00:01", 20.0),
                                   ("<img src=x>", 30.0)), start=1):
        body = {"event": "victim_found", "id": eid, "uav": "uav1", "t": 1.0,
                "position": {"x": x, "y": 5.0}, "tx_id": tx, "victim": tx, "radius_m": 1.5}
        view.apply("sar/uav1/events", json.dumps(body).encode())
    # a MAC address is an id; markup is not (the ground names it by the event instead)
    assert sorted(view.victims) == ["02:00:00:00:00:01", "phone-1", "uav1-3"]
    assert view.victims["phone-1"]["radius_m"] == 1.5


def test_each_declaration_is_judged_on_the_phone_it_names() -> None:
    from companion.sil.verdict import judge_phones

    truth = [("a", (10.0, 10.0)), ("b", (30.0, 10.0)), ("c", (50.0, 10.0))]
    declared = [{"tx_id": "a", "position": [11.0, 10.5], "steps": 20},
                {"tx_id": "b", "position": [10.0, 10.0], "steps": 21},   # at a's place: false
                {"tx_id": "ghost", "position": [50.0, 10.0], "steps": 30}]  # no such phone
    v = judge_phones(declared, truth, 2.0, unnamed=False)
    assert [(x.tx_id, x.outcome) for x in v.victims] == [("a", "found"), ("b", "false"),
                                                         ("c", "missed")]
    assert v.victims[1].distance_m == pytest.approx(20.0)
    assert v.false_finds == {"b": 1, "ghost": 1} and not v.success
    assert v.figures()["victim_success_rate"] == pytest.approx(1 / 3)
    # one phone served without an id: its declaration (tx_id None) is the mission's victim
    one = judge_phones([{"tx_id": None, "position": [10.5, 10.0], "steps": 3}], truth[:1], 2.0,
                       unnamed=True)
    assert one.success and one.victims[0].outcome == "found"
