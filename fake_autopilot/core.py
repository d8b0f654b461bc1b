"""The autopilot as its MAVLink clients see it: inbound messages in, messages out.

Pure: no sockets, no clocks. The shell hands in typed inbound messages with the link they came
on and the wall time (`handle`), advances simulated time (`step`), and drains `outbox`, a list
of (link or None for all links, Msg). Link failsafes run on the wall time passed in; the
vehicle (take-off, landing, disarm delays, battery) runs on simulated time.

This module routes; the rules live next door: `vehicle` (modes, arming, take-off, landing),
`flight` (one physics step), `failsafes`, `commands` (the MAV_CMD handler table), `setpoints`
(frames and masks), `params` and `messages` (building). `personality` says where PX4 and
ArduCopter differ.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from fake_autopilot import commands, failsafes, flight, messages
from fake_autopilot import personality as pers
from fake_autopilot.config import AutopilotConfig
from fake_autopilot.outbox import Outbox
from fake_autopilot.params import LIMIT_PARAMS, ParamStore
from fake_autopilot.protocol import (
    Accepted,
    Command,
    GpsGlobalOrigin,
    Heartbeat,
    Inbound,
    MissionClearAll,
    MissionCount,
    MissionRequestList,
    Msg,
    Other,
    ParamRequestList,
    ParamRequestRead,
    ParamSet,
    PositionTarget,
    RequestDataStream,
    SetMode,
    Severity,
)
from fake_autopilot.setpoints import SetpointRefused, read_target
from fake_autopilot.telemetry import DATA_STREAM_GROUPS, DataStream, Streams
from fake_autopilot.vehicle import Vehicle
from rf_world.mission import Mission
from sar_common.mav.ids import MavResult, ModeFlag, MsgId

__all__ = ["COMPID", "SYSID", "Autopilot"]

SYSID = 1
COMPID = 1


class Autopilot:
    """One simulated autopilot: its vehicle, parameters, streams and what it has to say."""

    def __init__(self, mission: Mission, config: AutopilotConfig) -> None:
        self.mission = mission
        self.config = config
        uav = mission.uav
        self.p = pers.build(config.personality, uav.altitude_m,
                            config.max_speed_mps or uav.speed_mps)
        self.counters: Counter[str] = Counter()
        self._signing_reported = 0
        self.out = Outbox()
        self.params = ParamStore(self.p.params, bytewise=self.p.param_bytewise,
                                 index_on_named_read=self.p.echo_index_on_named_read,
                                 on_change=self._param_changed)
        self.vehicle = Vehicle(mission, config, self.p, self.params, self.out, self.counters)
        unprompted = self.p.streams_unprompted or config.ardupilot_streams
        self.streams = Streams(self.p.stream_rates_hz if unprompted else {})
        self._inbound: dict[type[Inbound], Callable[[Any, int], None]] = {
            Heartbeat: self._on_heartbeat,
            Command: self._on_command,
            SetMode: self._on_set_mode,
            PositionTarget: self._on_position_target,
            ParamRequestRead: self._on_param_read,
            ParamRequestList: self._on_param_list,
            ParamSet: self._on_param_set,
            MissionRequestList: self._on_mission_request_list,
            MissionCount: self._on_mission_upload,
            MissionClearAll: self._on_mission_upload,
            GpsGlobalOrigin: self._on_gps_origin,
            RequestDataStream: self._on_request_data_stream,
            Accepted: self._ignore,
            Other: self._ignore,
        }

    # ==== what the shell reads ============================================================
    @property
    def outbox(self) -> list[tuple[int | None, Msg]]:
        """Messages waiting to be sent: (link or None for every link, Msg); `out.drain()`
        takes them."""
        return self.out.items

    @property
    def heartbeat_now(self) -> bool:
        """An extra HEARTBEAT is due at once (mode change, arming)."""
        return self.out.heartbeat_now

    @heartbeat_now.setter
    def heartbeat_now(self, value: bool) -> None:
        self.out.heartbeat_now = value

    @property
    def sim_t(self) -> float:
        return self.vehicle.sim_t

    @property
    def wall_hits(self) -> int:
        return self.vehicle.wall_hits

    def plan_pose(self) -> tuple[float, float, float, float]:
        """Ground truth in the plan frame: x, y, z (m) and heading (deg from north)."""
        return self.vehicle.plan_pose()

    def heartbeat(self) -> Msg:
        return messages.heartbeat(self.vehicle)

    def build(self, msg_id: int) -> Msg | None:
        """The message with id `msg_id` as it would be streamed now (None: not available)."""
        v = self.vehicle
        if msg_id == MsgId.LOCAL_POSITION_NED and self.config.faults.position_lost(v.flown_h_m):
            return None
        return messages.build(v, msg_id)

    def note_signing(self, refused: dict[str, int], now_wall: float) -> None:
        """Signing refusals so far, by reason: mirrored in the FAKE_SIG_* parameters and
        reported by one STATUSTEXT a second at most while the count grows."""
        total = sum(refused.values())
        if total == self._signing_reported:
            return
        p = self.params
        p["FAKE_SIG_REFUSED"] = float(total)
        p["FAKE_SIG_NOSIG"] = float(refused.get("unsigned", 0))
        p["FAKE_SIG_BAD"] = float(refused.get("bad_signature", 0))
        p["FAKE_SIG_REPLAY"] = float(refused.get("replay", 0))
        self.out.now_wall = now_wall
        before = len(self.out.items)
        self.out.text(Severity.WARNING,
                      f"Sig refused {total}: nosig {refused.get('unsigned', 0)} "
                      f"badsig {refused.get('bad_signature', 0)} replay {refused.get('replay', 0)}",
                      key="signing", every_s=1.0)
        if len(self.out.items) > before:
            self._signing_reported = total

    # ==== inbound =========================================================================
    def handle(self, m: Inbound, link: int, now_wall: float) -> None:
        """Process one inbound message that arrived on `link` at wall time `now_wall`."""
        self.vehicle.at(now_wall)
        if m.src_system == SYSID and m.src_component == COMPID:
            self.counters["own_id_rejected"] += 1
            return
        if getattr(m, "target_system", 0) not in (0, SYSID):
            self.counters["other_system"] += 1
            return
        if getattr(m, "target_component", 0) not in (0, COMPID):
            self.counters["other_component"] += 1
            return
        self.counters["rx_" + type(m).__name__] += 1
        self._inbound[type(m)](m, link)

    def _ignore(self, m: Inbound, link: int) -> None:
        """Counted above, used for nothing else (ODOMETRY, VISION_POSITION_ESTIMATE...)."""

    def _on_heartbeat(self, m: Heartbeat, link: int) -> None:
        if m.src_system == SYSID:
            failsafes.companion_heartbeat(self.vehicle)

    def _on_command(self, c: Command, link: int) -> None:
        if self.config.faults.refuses(c.command):   # fault injection: refused, not executed
            self.out.send(messages.command_ack(c, self.p.refused), link)
            self.counters[f"cmd_{c.command}_fault_refused"] += 1
            return
        result, after = commands.execute(self.vehicle, self.streams, c, link)
        self.out.send(messages.command_ack(c, result), link)
        for msg in after:
            self.out.send(msg, link)
        self.counters[f"cmd_{c.command}_{int(result)}"] += 1

    def _on_set_mode(self, m: SetMode, link: int) -> None:
        """SET_MODE (#11): no ACK; the heartbeat shows the result."""
        if m.base_mode & ModeFlag.CUSTOM_MODE_ENABLED:
            result = self.vehicle.set_mode(m.custom_mode)
            self.counters["set_mode_" + ("ok" if result == MavResult.ACCEPTED else "refused")] += 1

    def _on_position_target(self, m: PositionTarget, link: int) -> None:
        v = self.vehicle
        k = v.kin
        try:
            sp = read_target(m, self.p.frames.get(m.frame), (k.n, k.e, k.d, k.yaw), v.bounds)
        except SetpointRefused as refusal:
            v.refuse_setpoint(refusal.reason)
            return
        self.counters["setpoint_ok"] += 1
        v.accept_setpoint(sp)

    def _on_param_read(self, m: ParamRequestRead, link: int) -> None:
        if m.param_index < 0 and m.param_id not in self.params:
            self.counters["param_unknown"] += 1   # as recorded: no reply at all
            return
        answer = self.params.read(m)
        if answer is not None:
            self.out.send(answer, link)

    def _on_param_list(self, m: ParamRequestList, link: int) -> None:
        for msg in self.params.listing():
            self.out.send(msg, link)
        for line in self.p.versions_text:
            self.out.text(Severity.INFO, line)

    def _on_param_set(self, m: ParamSet, link: int) -> None:
        answer = self.params.set(m)
        if answer is None:
            self.counters["param_unknown"] += 1
            return
        self.out.send(answer)          # to every link, as a change notification

    def _param_changed(self, name: str, value: float) -> None:
        limit = LIMIT_PARAMS.get(name)
        if limit is not None:
            field, divisor = limit
            k = self.vehicle.kin
            k.limits = replace(k.limits, **{field: max(0.1, value / divisor)})

    def _on_mission_request_list(self, m: MissionRequestList, link: int) -> None:
        self.out.send(messages.mission_count(m), link)

    def _on_mission_upload(self, m: MissionCount | MissionClearAll, link: int) -> None:
        self.out.send(messages.mission_ack(m), link)

    def _on_gps_origin(self, m: GpsGlobalOrigin, link: int) -> None:
        """SET_GPS_GLOBAL_ORIGIN: the new origin, echoed as GPS_GLOBAL_ORIGIN to every link."""
        lat, lon, alt = m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3
        if abs(lat) <= 89.0 and abs(lon) <= 180.0 and -1000.0 <= alt <= 10000.0:
            self.vehicle.origin = (lat, lon, alt)
            self.out.send(messages.gps_global_origin(self.vehicle))
        else:
            self.counters["origin_refused"] += 1

    def _on_request_data_stream(self, m: RequestDataStream, link: int) -> None:
        """REQUEST_DATA_STREAM, the old rate request MAVProxy sends ArduPilot."""
        groups = (tuple(DATA_STREAM_GROUPS) if m.stream_id == DataStream.ALL
                  else (m.stream_id,))
        for g in groups:
            for mid in DATA_STREAM_GROUPS.get(g, ()):
                self.streams.set_rate_hz(link, mid, m.rate_hz if m.start else 0)

    # ==== simulated time ==================================================================
    def step(self, dt: float, now_wall: float) -> None:
        """Advance the vehicle by `dt` simulated seconds; `now_wall` drives link failsafes."""
        v = self.vehicle
        v.at(now_wall)
        v.sim_t += dt
        failsafes.check_links(v, self.config)
        v.battery.step(dt, v.armed, v.flying)
        failsafes.check_battery(v)
        flight.fly(v, dt)
