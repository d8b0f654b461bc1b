"""The asyncio shell: UDP links, the physics clock, telemetry, heartbeats, tlog and Zenoh.

Inbound datagrams are handled as they arrive (so a COMMAND_ACK leaves within the same event
loop turn); a tick task advances simulated time at `--speed K` in fixed physics steps and sends
whatever telemetry is due.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import time
from dataclasses import dataclass
from typing import Any

from fake_autopilot.config import AutopilotConfig
from fake_autopilot.core import Autopilot
from fake_autopilot.mavlink_adapter import Codec, Encoder
from fake_autopilot.protocol import Msg
from fake_autopilot.transports import LinkTransport, open_transport
from fake_autopilot.zenoh_pose import PosePublisher
from rf_world.mission import Mission
from sar_common.mav.links import LinkUrl
from sar_common.mav.signing import Verifier
from sar_common.mav.tlog import TlogWriter

__all__ = ["AutopilotServer", "run"]

POSE_PERIOD_S = 0.05        # sim seconds between Zenoh pose samples (20 Hz sim)
HEARTBEAT_PERIOD_S = 1.0    # sim seconds (as SITL with speed-up), but never slower than 1 Hz wall
TICK_BUDGET_S = 0.05        # wall seconds of physics per tick before the clock gives up
BEHIND_LIMIT_S = 0.25       # wall seconds behind before the simulated clock is reset
TLOG_FLUSH_STEPS = 200


@dataclass
class _Link:
    """One MAVLink link: its transport (`transports`) and its own encoder (sequence, signing
    link id)."""

    spec: LinkUrl
    encoder: Encoder
    io: LinkTransport

    @property
    def url(self) -> str:
        return self.io.url

    @property
    def local(self) -> tuple[str, int]:
        return self.io.local


class AutopilotServer:
    """One fake autopilot process: `await server.start()`, then `await server.serve()`."""

    def __init__(self, mission: Mission, config: AutopilotConfig,
                 log: logging.Logger | None = None) -> None:
        self.mission = mission
        self.config = config
        self.log = log or logging.getLogger("fake_autopilot")
        self.core = Autopilot(mission, config)
        key = config.signing_key
        self.codec = Codec(Verifier(key) if key is not None else None)
        self.counters = self.codec.counters
        self.links = [_Link(spec, Encoder(signing=key, link_id=i),
                            open_transport(i, spec, self.on_datagram, self.counters, self.log))
                      for i, spec in enumerate(config.links)]
        for i in range(len(self.links)):
            self.core.streams.add_link(i)
        self.tlog = TlogWriter(config.tlog) if config.tlog is not None else None
        self.pose: PosePublisher | None = None
        self._dt = 1.0 / config.physics_rate_hz
        self._stop = asyncio.Event()
        self._wall0 = 0.0
        self._sim0 = 0.0
        self._next_hb = 0.0
        self._pose_every = max(1, int(round(POSE_PERIOD_S * config.physics_rate_hz)))
        self.steps = 0
        self.tx_frames = 0
        self.rx_frames = 0
        self.overrun_sim_s = 0.0

    # ---- lifecycle ---------------------------------------------------------------------
    async def start(self) -> None:
        for link in self.links:
            await link.io.start()
        if self.config.zenoh:
            self.pose = PosePublisher(self.config.uav, self.config.zenoh_connect,
                                      self.config.zenoh_listen, self.log,
                                      self.config.zenoh_config_file)
        self._wall0 = time.monotonic()
        self._next_hb = self._wall0
        self._send_heartbeat()

    def ready_info(self) -> dict[str, Any]:
        """What the ready line reports (links with their bound ports)."""
        return {"personality": self.config.personality, "speed": self.config.speed,
                "mission": self.mission.name, "uav": self.config.uav,
                "links": [lk.url for lk in self.links],
                "local_ports": [lk.local[1] for lk in self.links],
                "zenoh": bool(self.pose and self.pose.active),
                "tlog": str(self.config.tlog) if self.config.tlog else None,
                "signing": self._signing_info()}

    def _signing_info(self) -> dict[str, Any] | None:
        """Signing on: the key's public fingerprint and the refusals so far, by reason."""
        key = self.config.signing_key
        if key is None:
            return None
        return {"key": key.fingerprint, "refused": dict(self.codec.refused)}

    def stop(self) -> None:
        self._stop.set()

    async def serve(self) -> None:
        """Run until `stop()`."""
        tick = min(0.005, max(0.001, self._dt / self.config.speed))
        try:
            while not self._stop.is_set():
                try:
                    self.tick()
                except Exception:  # noqa: BLE001 - keep flying; the log shows the bug
                    self.counters["tick_crash"] += 1
                    self.log.exception("tick failed")
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._stop.wait(), timeout=tick)
        finally:
            self.close()

    def close(self) -> None:
        for link in self.links:
            link.io.close()
        if self.pose is not None:
            self.pose.close()
        if self.tlog is not None:
            self.tlog.close()

    def stats(self) -> dict[str, Any]:
        return {"sim_s": round(self.core.sim_t, 3), "steps": self.steps,
                "rx_frames": self.rx_frames, "tx_frames": self.tx_frames,
                "wall_hits": self.core.wall_hits,
                "battery_pct": round(self.core.vehicle.battery.fraction * 100, 2),
                "battery_failsafe": ("none", "rtl", "land")[self.core.vehicle.battery_stage],
                "out_of_battery_in_air": self.core.vehicle.out_of_battery_in_air,
                "setpoints_refused": int(self.core.params["FAKE_SP_REFUSED"]),
                "bad_input": dict(self.codec.counters),
                "handled": dict(self.core.counters),
                "overrun_sim_s": round(self.overrun_sim_s, 3),
                "signing": self._signing_info(),
                **({"faults": self.core.config.faults.summary()}
                   if self.core.config.faults.any else {})}

    # ---- inbound -----------------------------------------------------------------------
    def on_datagram(self, link_id: int, data: bytes, addr: Any) -> None:
        now = time.monotonic()
        link = self.links[link_id]
        try:
            msgs, frames = self.codec.decode(data)
        except Exception:  # noqa: BLE001 - never let a datagram kill the autopilot
            self.counters["decoder_crash"] += 1
            return
        # With signing, only a peer that sent an accepted frame is answered.
        if msgs or self.codec.verifier is None:
            link.io.admit(addr, now)
        if self.tlog is not None:
            t = time.time()
            for fr in frames:
                self.tlog.write(fr, t)
        self.rx_frames += len(msgs)
        for m in msgs:
            try:
                self.core.handle(m, link_id, now)
            except Exception:  # noqa: BLE001
                self.counters["handler_crash"] += 1
                self.log.exception("handling %s failed", type(m).__name__)
        self.core.params["FAKE_BAD_FRAMES"] = float(self.codec.bad_frames)
        if self.codec.verifier is not None:
            self.core.note_signing(self.codec.refused, now)
        self.flush()

    # ---- outbound ----------------------------------------------------------------------
    def _sendto(self, link: _Link, frame: bytes, now: float) -> None:
        if not link.io.send(frame, now):
            return
        self.tx_frames += 1
        if self.tlog is not None:
            self.tlog.write(frame)

    def send(self, link_id: int | None, msg: Msg) -> None:
        now = time.monotonic()
        targets = self.links if link_id is None else [self.links[link_id]]
        for link in targets:
            try:
                frame = link.encoder.encode(msg)
            except Exception:  # noqa: BLE001
                self.counters["encode_errors"] += 1
                self.log.exception("encoding %s failed", msg.name)
                return
            self._sendto(link, frame, now)

    def flush(self) -> None:
        core = self.core
        for link_id, msg in core.out.drain():
            self.send(link_id, msg)
        if core.heartbeat_now:
            core.heartbeat_now = False
            self._send_heartbeat()

    def _send_heartbeat(self) -> None:
        self.send(None, self.core.heartbeat())

    # ---- the clock ---------------------------------------------------------------------
    def tick(self) -> None:
        """Advance physics to the wall clock, then send heartbeats and due telemetry."""
        now = time.monotonic()
        core = self.core
        target = self._sim0 + (now - self._wall0) * self.config.speed
        dt = self._dt
        deadline = time.perf_counter() + TICK_BUDGET_S
        while core.sim_t + dt <= target + 1e-9:
            core.step(dt, now)
            self.steps += 1
            if self.steps % self._pose_every == 0:
                self._publish_pose()
            if core.outbox or core.heartbeat_now:
                self.flush()
            if time.perf_counter() > deadline:
                behind = target - core.sim_t
                if behind > BEHIND_LIMIT_S * self.config.speed:
                    self.overrun_sim_s += behind
                    self._sim0 = core.sim_t
                    self._wall0 = now
                break
        if self.codec.verifier is not None:
            core.note_signing(self.codec.refused, now)
        if now >= self._next_hb:
            period = HEARTBEAT_PERIOD_S / max(1.0, self.config.speed)
            self._next_hb = max(self._next_hb + period, now - period / 2)
            self._send_heartbeat()
        built: dict[int, Msg | None] = {}
        for link_id, mid in core.streams.due(now, self.config.speed):
            link = self.links[link_id]
            if not link.io.has_peers:
                continue   # a server link nobody has talked to yet
            if mid not in built:
                built[mid] = core.build(mid)
            msg = built[mid]
            if msg is not None:
                self.send(link_id, msg)
        self.flush()
        if self.tlog is not None and self.steps % TLOG_FLUSH_STEPS == 0:
            self.tlog.flush()

    def _publish_pose(self) -> None:
        if self.pose is not None:
            x, y, z, h = self.core.plan_pose()
            self.pose.publish(self.core.sim_t, x, y, z, h)


async def run(mission: Mission, config: AutopilotConfig, log: logging.Logger,
              ready: Any = None) -> AutopilotServer:
    """Start a server, report readiness through `ready(info)`, serve until cancelled."""
    server = AutopilotServer(mission, config, log)
    await server.start()
    if ready is not None:
        ready(server.ready_info())
    loop = asyncio.get_running_loop()
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, server.stop)
    await server.serve()
    log.info("stopped: %s", json.dumps(server.stats()))
    return server
