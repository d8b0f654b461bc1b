"""The ground's web application (aiohttp): one page, its plan, a WebSocket of updates, commands.

Routes: `GET /` the page; `GET /api/plan` the plan (`plan.plan_json`); `GET /api/state` what
the ground knows now (`GroundView.snapshot`); `GET /ws` a WebSocket that sends
`{"type": "hello", "plan", "broker"}`, the snapshot, then every update; `POST /api/cmd` with
`{"uav": ID | "all", "cmd": "land" | "rtl" | "abort"}` publishes the command (200 with the
topics, 400 bad request, 404 unknown drone, 503 broker down); `/static/` the page's files.
With `logins` (`--secure`) everything but the login page and the static files needs a session.
A POST or WebSocket from another origin is refused (403).
"""

from __future__ import annotations

import asyncio
import contextlib
import importlib.resources
import json
import logging
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from companion.flight.mqtt import parse_command
from companion.ground.auth import COOKIE, Logins
from companion.ground.bridge import BrokerDown, MqttBridge, UnknownDrone
from companion.ground.view import UAV_ID

__all__ = ["STATIC", "make_app"]

STATIC = Path(str(importlib.resources.files("companion.ground") / "static"))

_BRIDGE = web.AppKey("bridge", MqttBridge)
_PLAN = web.AppKey("plan", dict)
_LOGINS = web.AppKey("logins", Logins)
_LOG = web.AppKey("log", logging.Logger)
_OPEN_PATHS = ("/login", "/static/")


def make_app(*, plan: dict[str, Any], bridge: MqttBridge, logger: logging.Logger,
             logins: Logins | None = None) -> web.Application:
    """The application; `bridge` must be entered (connected) by the caller."""
    app = web.Application(middlewares=[_guard], client_max_size=64 * 1024)
    app[_BRIDGE] = bridge
    app[_PLAN] = plan
    app[_LOG] = logger
    if logins is not None:
        app[_LOGINS] = logins
    app.router.add_get("/", _index)
    app.router.add_get("/api/plan", _plan)
    app.router.add_get("/api/state", _state)
    app.router.add_get("/ws", _ws)
    app.router.add_post("/api/cmd", _cmd)
    app.router.add_get("/login", _login_page)
    app.router.add_post("/login", _login)
    app.router.add_post("/logout", _logout)
    app.router.add_static("/static/", STATIC, follow_symlinks=False)
    return app


@web.middleware
async def _guard(request: web.Request, handler: Any) -> web.StreamResponse:
    """Same-origin for anything that acts; a session for anything but the login (secure)."""
    if request.method == "POST" or request.path == "/ws":
        origin = request.headers.get("Origin")
        if origin is not None and origin.split("://", 1)[-1] != request.host:
            raise web.HTTPForbidden(text="cross-origin request refused")
    logins = request.app.get(_LOGINS)
    if logins is not None and not request.path.startswith(_OPEN_PATHS) and \
            not logins.valid(request.cookies.get(COOKIE)):
        if request.path == "/":
            raise web.HTTPFound("/login")
        raise web.HTTPUnauthorized(text="log in first")
    response: web.StreamResponse = await handler(request)
    if isinstance(response, web.Response):
        response.headers.setdefault("Cache-Control", "no-store")
        response.headers.setdefault("X-Content-Type-Options", "nosniff")
    return response


async def _index(request: web.Request) -> web.StreamResponse:
    return web.FileResponse(STATIC / "index.html")


async def _plan(request: web.Request) -> web.Response:
    return web.json_response(request.app[_PLAN])


async def _state(request: web.Request) -> web.Response:
    bridge = request.app[_BRIDGE]
    return web.json_response({**bridge.view.snapshot(),
                              "broker": {"connected": bridge.connected.is_set(),
                                         "url": str(bridge.url)}})


async def _ws(request: web.Request) -> web.WebSocketResponse:
    bridge = request.app[_BRIDGE]
    ws = web.WebSocketResponse(heartbeat=10.0)
    await ws.prepare(request)
    queue = bridge.subscribe()
    try:
        await ws.send_json({"type": "hello", "plan": request.app[_PLAN],
                            "broker": {"connected": bridge.connected.is_set(),
                                       "url": str(bridge.url)}})
        await ws.send_json(bridge.view.snapshot())
        reader = asyncio.create_task(_drain(ws))
        try:
            while not ws.closed:
                getter = asyncio.create_task(queue.get())
                done, _ = await asyncio.wait({getter, reader},
                                             return_when=asyncio.FIRST_COMPLETED)
                if getter not in done:
                    getter.cancel()
                    break
                update = getter.result()
                if update is None:  # fell behind: the page reconnects and gets a snapshot
                    break
                await ws.send_json(update)
        finally:
            reader.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await reader
    except (ConnectionResetError, RuntimeError):
        pass  # the page went away
    finally:
        bridge.unsubscribe(queue)
        await ws.close()
    return ws


async def _drain(ws: web.WebSocketResponse) -> None:
    """Read (and ignore) what the page sends, until it closes."""
    async for msg in ws:
        if msg.type in (WSMsgType.ERROR, WSMsgType.CLOSE):
            break


async def _cmd(request: web.Request) -> web.Response:
    try:
        body = await request.json()
    except (json.JSONDecodeError, UnicodeDecodeError, ValueError):
        raise web.HTTPBadRequest(text="expected a JSON body {\"uav\", \"cmd\"}") from None
    if not isinstance(body, dict):
        raise web.HTTPBadRequest(text="expected a JSON object {\"uav\", \"cmd\"}")
    uav, word = body.get("uav"), body.get("cmd")
    if not isinstance(uav, str) or not (uav == "all" or UAV_ID.fullmatch(uav)):
        raise web.HTTPBadRequest(text=f"uav: expected a drone id or 'all', got {uav!r}"[:200])
    if not isinstance(word, str):
        raise web.HTTPBadRequest(text="cmd: expected land, rtl or abort")
    try:
        cmd = parse_command(word.encode())
    except ValueError as exc:
        raise web.HTTPBadRequest(text=f"cmd: {exc}") from None
    try:
        sent = await request.app[_BRIDGE].command(uav, cmd)
    except UnknownDrone as exc:
        raise web.HTTPNotFound(text=str(exc)) from None
    except BrokerDown as exc:
        raise web.HTTPServiceUnavailable(text=str(exc)) from None
    return web.json_response({"cmd": cmd, "sent": sent})


_LOGIN_HTML = """<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>Ground: log in</title><link rel="stylesheet" href="/static/ground.css"></head>
<body class="login"><form method="post" action="/login" data-testid="login">
<h1>Search and rescue: ground</h1>{error}
<label>User <input name="user" autocomplete="username" required></label>
<label>Password <input name="password" type="password" autocomplete="current-password"
required></label><button type="submit">Log in</button></form></body></html>"""


async def _login_page(request: web.Request) -> web.Response:
    return web.Response(text=_LOGIN_HTML.format(error=""), content_type="text/html")


async def _login(request: web.Request) -> web.Response:
    logins = request.app.get(_LOGINS)
    if logins is None:
        raise web.HTTPFound("/")
    form = await request.post()
    token = logins.login(str(form.get("user", "")), str(form.get("password", "")))
    if token is None:
        request.app[_LOG].warning("failed ground login from %s", request.remote)
        return web.Response(status=401, content_type="text/html", text=_LOGIN_HTML.format(
            error='<p class="error">Wrong user or password.</p>'))
    response = web.Response(status=302, headers={"Location": "/"})
    response.set_cookie(COOKIE, token, httponly=True, samesite="Strict",
                        secure=request.secure, path="/")
    return response


async def _logout(request: web.Request) -> web.Response:
    logins = request.app.get(_LOGINS)
    if logins is not None:
        logins.logout(request.cookies.get(COOKIE))
    response = web.Response(status=302, headers={"Location": "/login"})
    response.del_cookie(COOKIE, path="/")
    return response
