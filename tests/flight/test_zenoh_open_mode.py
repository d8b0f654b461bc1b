"""Open mode: a session meets only the endpoints it is given (issue 17: through Zenoh's gossip
the companion connected by itself to a rogue peer that had merely connected to rf-world)."""

from __future__ import annotations

import json
import threading
import time
import uuid

import zenoh
from testkit import free_port, wait_until

from sar_common.zenoh import RssSample, rss_key, zenoh_config


def _counting_subscriber(session: zenoh.Session, key: str) -> tuple[object, list[bytes]]:
    got: list[bytes] = []
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        with lock:
            got.append(sample.payload.to_bytes())

    return session.declare_subscriber(key, on_sample), got


def _gossiping(conf: zenoh.Config) -> zenoh.Config:
    conf.insert_json5("scouting/gossip/enabled", json.dumps(True))
    return conf


def test_a_rogue_peer_reaches_only_who_names_it() -> None:
    key = rss_key(f"t{uuid.uuid4().hex[:6]}")
    world_ep = f"tcp/127.0.0.1:{free_port()}"
    rogue_ep = f"tcp/127.0.0.1:{free_port()}"
    # rf-world (or any peer between) gossiping as Zenoh does by default: the companion's own
    # configuration must keep it away from the peers it hears of.
    rf_world = zenoh.open(_gossiping(zenoh_config(listen=[world_ep])))
    companion = zenoh.open(zenoh_config(connect=[world_ep]))
    # The witness, with Zenoh's default (gossip on), shows that the rogue does spread.
    witness = zenoh.open(_gossiping(zenoh_config(connect=[world_ep])))
    # A companion that is given the rogue's endpoint does hear it.
    trusting = zenoh.open(zenoh_config(connect=[world_ep, rogue_ep]))
    sessions = [companion, witness, trusting, rf_world]
    try:
        subs = [_counting_subscriber(s, key) for s in (companion, witness, trusting)]
        (_, at_companion), (_, at_witness), (_, at_trusting) = subs
        # The rogue: a default Zenoh peer (gossip on) that connects to rf-world.
        rogue = zenoh.open(_gossiping(zenoh_config(connect=[world_ep], listen=[rogue_ep])))
        sessions.insert(0, rogue)
        pub = rogue.declare_publisher(key)
        lure = RssSample(t=1.0, seq=1, rss_dbm=-20.0, frequency_hz=2.4e9, heading_deg=0.0,
                         antenna="omni").to_json()

        def witnessed() -> bool:
            pub.put(lure)
            return len(at_witness) >= 20 and len(at_trusting) >= 20

        wait_until(witnessed, 30, "the rogue's samples at the gossiping and the trusting peer",
                   poll_s=0.02)
        # The rogue's samples had time to spread; the companion got none of them.
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            pub.put(lure)
            time.sleep(0.01)
        assert at_companion == [], f"{len(at_companion)} rogue samples reached the companion"
        assert len(at_witness) >= 20 and len(at_trusting) >= 20
    finally:
        for s in sessions:
            s.close()
