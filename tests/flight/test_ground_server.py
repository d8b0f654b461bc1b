"""`companion ground` against a real Mosquitto: what drones publish reaches the page's state and
WebSocket, garbage does not, the operator's commands go out on `sar/<uav>/cmd`, and the
`--secure` login keeps the page closed to whoever has no password."""

from __future__ import annotations

import asyncio
import base64
import json
import logging
import subprocess
from pathlib import Path
from typing import Any

import aiohttp
import aiomqtt
import numpy as np
import pytest
from flight_support import FP2, Proc, mosquitto
from testkit import REPO, console_script, free_port, wait_until, wait_until_async

from companion.flight.belief_grid import BeliefGrid, decode_belief
from companion.flight.mission_file import FlightMission
from companion.flight.mqtt import BrokerUrl
from companion.ground.auth import COOKIE, Logins
from companion.ground.bridge import MqttBridge
from companion.ground.plan import plan_json
from companion.ground.server import make_app
from companion.ground.view import GroundView

GROUND = [console_script("companion"), "ground"]


def _get(port: int, path: str) -> Any:
    async def main() -> Any:
        async with aiohttp.ClientSession() as s, s.get(f"http://127.0.0.1:{port}{path}") as r:
            return await r.json()
    return asyncio.run(main())


def _up(port: int) -> bool:
    try:
        return bool(_get(port, "/api/state")["broker"]["connected"])
    except (aiohttp.ClientError, OSError):
        return False


def _belief_body(grid_shape: tuple[int, int]) -> dict[str, Any]:
    mission = FlightMission.load(FP2)
    grid = mission.grid()
    assert grid.shape == grid_shape
    u8 = np.zeros(grid.shape, dtype=np.uint8)
    u8[27, 38] = 255
    return {"t": 1.0, **BeliefGrid(grid, u8, 0.2, (38.0, 27.0)).json()}


async def _publish(port: int, uav: str, messages: list[tuple[str, bytes]]) -> None:
    async with aiomqtt.Client("127.0.0.1", port) as client:
        for leaf, payload in messages:
            await client.publish(f"sar/{uav}/{leaf}" if "/" not in leaf else leaf, payload,
                                 qos=1)


def test_ground_relays_drones_and_commands(tmp_path: Path) -> None:
    uav = "g1"
    web_port = free_port()
    with mosquitto() as broker:
        ground = Proc([*GROUND, str(FP2), "--mqtt", broker.url, "--listen",
                       f"127.0.0.1:{web_port}"], tmp_path / "ground.log")
        try:
            wait_until(lambda: _up(web_port), 20, "companion ground up and connected")
            shape = tuple(_get(web_port, "/api/plan")["grid"]["shape"])
            good = [
                ("telemetry", json.dumps({"t": 1.0, "x": 5.0, "y": 5.0, "z": 1.5,
                                          "heading_deg": 90.0, "rss_dbm": -60.5,
                                          "state": "searching"}).encode()),
                ("telemetry", json.dumps({"t": 2.0, "x": 6.0, "y": 5.0, "z": 1.5,
                                          "heading_deg": 90.0, "rss_dbm": None}).encode()),
                ("belief", json.dumps(_belief_body(shape)).encode()),  # type: ignore[arg-type]
                ("events", json.dumps({"event": "victim_found", "id": 7, "uav": uav, "t": 3.0,
                                       "position": {"x": 37.5, "y": 26.5},
                                       "reason": "posterior mass 0.9"}).encode()),
            ]
            garbage = [
                ("telemetry", b"\xff\xfe not json"),
                ("telemetry", b'{"x": "5", "y": 5}'),
                ("telemetry", b'{"x": NaN, "y": 5}'),
                ("status", b"[1, 2]"),
                ("events", b'{"event": "victim_found", "id": 8}'),  # no position
                ("belief", json.dumps({**_belief_body(shape),  # type: ignore[arg-type]
                                       "shape": [2, 2]}).encode()),
                ("sar/../x/telemetry", b'{"x": 1, "y": 1}'),
            ]
            # A duplicate (events are delivered at least once) is dropped.
            asyncio.run(_publish(broker.port, uav, [*garbage, *good, good[-1]]))

            def state() -> dict[str, Any]:
                return dict(_get(web_port, "/api/state"))
            wait_until(lambda: len(state()["victims"]) == 1 and uav in state()["beliefs"]
                       and len(state()["uavs"][0]["trail"]) == 2, 20, "the ground's state")
            s = state()
            assert [u["uav"] for u in s["uavs"]] == [uav]  # the bad topic made no drone
            drone = s["uavs"][0]
            assert (drone["x"], drone["y"], drone["state"]) == (6.0, 5.0, "searching")
            assert drone["trail"] == [[5.0, 5.0], [6.0, 5.0]]
            victim = s["victims"][0]
            assert victim["id"] == f"{uav}-7" and victim["uav"] == uav
            assert (victim["x"], victim["y"]) == (37.5, 26.5)
            assert victim["radius_m"] == FlightMission.load(FP2).found_radius_m
            assert [e["id"] for e in s["events"]] == [7]
            posterior = decode_belief(s["beliefs"][uav])
            assert posterior[27, 38] == pytest.approx(0.2) and posterior.sum() == \
                pytest.approx(0.2)
            asyncio.run(_commands(broker.port, web_port, uav))
        finally:
            ground.stop()


async def _commands(mqtt_port: int, web_port: int, uav: str) -> None:
    base = f"http://127.0.0.1:{web_port}"
    got: list[tuple[str, bytes]] = []
    async with aiomqtt.Client("127.0.0.1", mqtt_port) as sub:
        await sub.subscribe("sar/+/cmd", qos=1)

        async def listen() -> None:
            async for m in sub.messages:
                got.append((m.topic.value, m.payload if isinstance(m.payload, bytes) else b""))
        task = asyncio.create_task(listen())
        try:
            async with aiohttp.ClientSession() as s:
                async with s.post(f"{base}/api/cmd", json={"uav": uav, "cmd": "land"}) as r:
                    assert r.status == 200, await r.text()
                    assert (await r.json())["sent"] == [f"sar/{uav}/cmd"]
                async with s.post(f"{base}/api/cmd", json={"uav": "all", "cmd": "rtl"}) as r:
                    assert r.status == 200
                for body, status in (({"uav": uav, "cmd": "explode"}, 400),
                                     ({"uav": "nobody", "cmd": "land"}, 404),
                                     ({"uav": "a/b", "cmd": "land"}, 400),
                                     ([1, 2], 400)):
                    async with s.post(f"{base}/api/cmd", json=body) as r:
                        assert r.status == status, (body, await r.text())
                async with s.post(f"{base}/api/cmd", json={"uav": uav, "cmd": "land"},
                                  headers={"Origin": "http://evil.example"}) as r:
                    assert r.status == 403
                # The page's WebSocket: the plan, then the snapshot with the victim.
                async with s.ws_connect(f"{base}/ws") as ws:
                    hello = await ws.receive_json(timeout=10)
                    snap = await ws.receive_json(timeout=10)
                assert hello["type"] == "hello" and hello["plan"]["name"] == "floorplan2"
                assert snap["type"] == "snapshot" and len(snap["victims"]) == 1
            await wait_until_async(lambda: len(got) == 2, 10, "two commands on the broker")
        finally:
            task.cancel()
    assert got[0] == (f"sar/{uav}/cmd", b'{"cmd": "land"}')
    assert json.loads(got[1][1]) == {"cmd": "rtl"}


def test_ground_refuses_secure_without_credentials(tmp_path: Path) -> None:
    res = subprocess.run([*GROUND, str(FP2), "--secure"], capture_output=True, text=True,
                         cwd=REPO, timeout=60, env={"PATH": "/usr/bin:/bin"})
    assert res.returncode == 2
    assert "--ui-password-file" in res.stderr
    pw = tmp_path / "ui.password"
    pw.write_text("s3cret\n")
    res = subprocess.run([*GROUND, str(FP2), "--secure", "--ui-password-file", str(pw),
                          "--mqtt", "mqtt://127.0.0.1:1"], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert res.returncode == 2
    assert "mqtts://USER@HOST" in res.stderr
    res = subprocess.run([*GROUND, str(FP2), "--listen", "nowhere"], capture_output=True,
                         text=True, cwd=REPO, timeout=60)
    assert res.returncode == 2 and "--listen" in res.stderr


async def test_secure_page_needs_a_login() -> None:
    """The login itself (the --secure broker side is `companion sil --secure`'s): in-process,
    the real application on a real port, with a real broker."""
    with mosquitto() as broker:
        plan = plan_json(FlightMission.load(FP2))
        view = GroundView(found_radius_m=2.0)
        log = logging.getLogger("test.ground")
        async with MqttBridge(url=BrokerUrl.parse(broker.url), view=view, logger=log) as bridge:
            app = make_app(plan=plan, bridge=bridge, logger=log,
                           logins=Logins("operator", "s3cret"))
            runner = aiohttp.web.AppRunner(app)
            await runner.setup()
            port = free_port()
            await aiohttp.web.TCPSite(runner, "127.0.0.1", port).start()
            base = f"http://127.0.0.1:{port}"
            try:
                # unsafe: keep cookies from an IP address host (127.0.0.1), as a browser does
                async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as s:
                    async with s.get(f"{base}/", allow_redirects=False) as r:
                        assert r.status == 302 and r.headers["Location"] == "/login"
                    for path in ("/api/state", "/api/plan", "/ws"):
                        async with s.get(f"{base}{path}") as r:
                            assert r.status == 401, path
                    async with s.post(f"{base}/login", data={"user": "operator",
                                                             "password": "wrong"}) as r:
                        assert r.status == 401
                    async with s.post(f"{base}/login", allow_redirects=False,
                                      data={"user": "operator", "password": "s3cret"}) as r:
                        assert r.status == 302
                        assert r.cookies[COOKIE]["httponly"]
                    async with s.get(f"{base}/api/plan") as r:
                        assert r.status == 200 and (await r.json())["name"] == "floorplan2"
                    async with s.get(f"{base}/") as r:
                        page = await r.text()
                        assert "leaflet.js" in page and "broker" in page
                        assert "s3cret" not in page
            finally:
                await runner.cleanup()


def test_plan_openings_lie_on_their_walls() -> None:
    plan = plan_json(FlightMission.load(FP2))
    materials = {w["material"] for w in plan["walls"]}
    assert materials == {"concrete", "brick", "plasterboard"}
    assert sum(w["outer"] for w in plan["walls"]) == 4
    door = plan["openings"][0]
    # floorplan2's door at (41, 34), 1.2 m wide, in the victim room's north wall (y = 34).
    assert door["kind"] == "door"
    assert door["from"] == [40.4, 34.0] and door["to"] == [41.6, 34.0]


def test_belief_grid_round_trip() -> None:
    """Quantised to 1/255 of the peak: decoding gives the posterior back to within that."""
    grid = FlightMission.load(FP2).grid()
    rng = np.random.default_rng(0)
    p = rng.random(grid.shape)
    p /= p.sum()

    class Posterior:
        def belief(self) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
            iy, ix = np.indices(grid.shape)
            xy = np.stack([grid.origin_x + ix.ravel() * grid.spacing_m,
                           grid.origin_y + iy.ravel() * grid.spacing_m], axis=1)
            return xy, p.ravel(), (10.0, 12.0)

    from companion.flight.belief_grid import belief_grid
    snap = belief_grid(Posterior(), grid)
    assert snap is not None
    body = snap.json()
    assert body["target"] == [10.0, 12.0] and body["shape"] == [grid.ny, grid.nx]
    back = decode_belief(body)
    assert np.abs(back - p).max() <= p.max() / 255 / 2 + 1e-12
    assert len(base64.b64decode(body["data"])) == grid.n_states
    assert belief_grid(object(), grid) is None  # a cell policy shows no belief


def test_view_drops_garbage_and_never_raises() -> None:
    """Whatever arrives on the drones' topics, the view drops what it cannot use and keeps
    going: random bytes, JSON of the wrong shape, and good messages with one field mangled."""
    rng = np.random.default_rng(1)
    view = GroundView(found_radius_m=2.0)
    good = {"telemetry": {"t": 1.0, "x": 5.0, "y": 5.0, "z": 1.5, "heading_deg": 0.0},
            "status": {"state": "searching", "position": {"x": 1.0, "y": 2.0, "z": 1.0},
                       "steps": 3},
            "events": {"event": "victim_found", "id": 1, "position": {"x": 1.0, "y": 2.0}},
            "belief": {"origin": [0, 0], "spacing_m": 1.0, "shape": [1, 2], "p_max": 0.5,
                       "data": base64.b64encode(b"\x00\xff").decode(), "target": [1, 1]}}
    wrong: list[Any] = [None, "x", -1, 1e309, float("nan"), [], {}, True, [1, 2, 3], {"x": 1}]
    accepted = 0
    for i in range(3000):
        kind = str(rng.choice(list(good)))
        body: Any = json.loads(json.dumps(good[kind]))
        if i % 3 == 0:
            payload = rng.bytes(int(rng.integers(0, 64)))
        else:
            key = str(rng.choice(list(body)))
            body[key] = wrong[int(rng.integers(len(wrong)))]
            if kind == "events":
                body["id"] = i
            payload = json.dumps(body).encode()
        accepted += bool(view.apply(f"sar/u{i % 3}/{kind}", payload))
    assert view.dropped > 1000 and accepted > 100
    assert view.dropped + accepted == 3000
    for u in view.uavs.values():
        assert u.x is None or np.isfinite(u.x)


def test_ground_stays_live_through_a_broker_restart(tmp_path: Path) -> None:
    """The broker goes away and comes back on the same port: the ground says so, reconnects
    by itself and relays again, with what it knew before kept."""
    web_port = free_port()
    with mosquitto() as broker:
        ground = Proc([*GROUND, str(FP2), "--mqtt", broker.url, "--listen",
                       f"127.0.0.1:{web_port}"], tmp_path / "ground.log")
        try:
            wait_until(lambda: _up(web_port), 20, "companion ground up and connected")

            def telemetry(x: float) -> None:
                asyncio.run(_publish(broker.port, "r1", [("telemetry", json.dumps(
                    {"x": x, "y": 5.0}).encode())]))

            def at(x: float) -> bool:
                uavs = _get(web_port, "/api/state")["uavs"]
                return bool(uavs) and uavs[0]["x"] == x
            telemetry(5.0)
            wait_until(lambda: at(5.0), 10, "the first position")
            broker.stop()
            wait_until(lambda: not _get(web_port, "/api/state")["broker"]["connected"], 20,
                       "the ground to see the broker gone")
            broker.start()
            wait_until(lambda: _up(web_port), 30, "the ground to reconnect")
            telemetry(7.0)
            wait_until(lambda: at(7.0), 10, "a position after the restart")
            assert _get(web_port, "/api/state")["uavs"][0]["trail"] == [[5.0, 5.0], [7.0, 5.0]]
        finally:
            ground.stop()


@pytest.mark.parametrize(("args", "needle"), [(("--ground", "--no-mqtt"), "needs the MQTT"),
                                              (("--ground=nowhere",), "--ground")])
def test_sil_ground_bad_input_is_exit_2(args: tuple[str, ...], needle: str) -> None:
    res = subprocess.run([console_script("companion"), "sil", str(FP2), *args],
                         capture_output=True, text=True, cwd=REPO, timeout=120)
    assert res.returncode == 2, res.stdout + res.stderr
    assert needle in res.stderr
