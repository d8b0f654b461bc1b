"""The shared MAVLink contracts (`sar_common.mav`): link URLs, mode numbers, masks, tlogs."""

from __future__ import annotations

from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sar_common.mav.ids import MASK_POSITION, MASK_POSITION_YAW, Frame, MsgId, TypeMask
from sar_common.mav.links import LinkUrl, LinkUrlError
from sar_common.mav.modes import (
    CopterMode,
    Px4Mode,
    custom_mode_of_command,
    position_control_mode,
    px4_main_sub,
)
from sar_common.mav.tlog import TlogWriter
from sar_common.mav.wire import frame_msg_id


# Every form the autopilot's and the companion's parsers accepted before they became one.
@pytest.mark.parametrize("url,want", [
    ("udpout://127.0.0.1:14540", ("out", "127.0.0.1", 14540, 0)),
    ("udpin://0.0.0.0:0", ("in", "0.0.0.0", 0, 0)),
    ("udpin://0.0.0.0:14540", ("in", "0.0.0.0", 14540, 0)),
    ("udp:127.0.0.1:14550", ("in", "127.0.0.1", 14550, 0)),
    ("udp://:14550", ("in", "0.0.0.0", 14550, 0)),
    ("udpin:14540", ("in", "0.0.0.0", 14540, 0)),
    ("udpout://:14540", ("out", "127.0.0.1", 14540, 0)),
    ("UDPIN://127.0.0.1:5", ("in", "127.0.0.1", 5, 0)),
    ("udp-server://127.0.0.1:5", ("in", "127.0.0.1", 5, 0)),
    ("udpserver://127.0.0.1:5", ("in", "127.0.0.1", 5, 0)),
    ("udp-client://127.0.0.1:5", ("out", "127.0.0.1", 5, 0)),
    ("udpclient://127.0.0.1:5", ("out", "127.0.0.1", 5, 0)),
    ("udpout:127.0.0.1:14540?bind=14580", ("out", "127.0.0.1", 14540, 14580)),
    ("udpin://[::1]:14540", ("in", "::1", 14540, 0)),
    ("  udpout://localhost:14540 ", ("out", "localhost", 14540, 0)),
    ("udpout://autopilot:14540", ("out", "autopilot", 14540, 0)),   # a name, resolved on open
    ("tcp:127.0.0.1:5760", ("out", "127.0.0.1", 5760, 0)),          # ArduPilot SITL, mavutil
    ("tcp://autopilot:5760", ("out", "autopilot", 5760, 0)),
    ("tcpout://autopilot:5760", ("out", "autopilot", 5760, 0)),
    ("tcpin://0.0.0.0:5760", ("in", "0.0.0.0", 5760, 0)),
    ("tcpin:5760", ("in", "0.0.0.0", 5760, 0)),
])
def test_link_url_forms(url: str, want: tuple[str, str, int, int]) -> None:
    u = LinkUrl.parse(url)
    assert (u.mode, u.host, u.port, u.bind_port) == want
    assert u.transport == ("tcp" if url.strip().lower().startswith("tcp") else "udp")
    assert LinkUrl.parse(str(u)) == u                    # str() is a URL that reads back


@pytest.mark.parametrize("url", ["sctp://1.2.3.4:5", "udpout://127.0.0.1", "udpout://127.0.0.1:0",
                                 "tcp://1.2.3.4:0", "tcpin://0.0.0.0:5?bind=6",
                                 "udpout://bad host:5",
                                 "udpout://127.0.0.1:99999", "garbage", "udpin://1.2.3.4:x",
                                 "udpin://1.2.3.4:5?bind=6", "udpout://1.2.3.4:5?bind=x",
                                 "udpout://1.2.3.4:5?hz=2"])
def test_bad_link_urls_name_the_url(url: str) -> None:
    with pytest.raises(LinkUrlError) as err:
        LinkUrl.parse(url)
    assert err.value.url == url and "--link" in str(err.value)


def test_numeric_host_refuses_names() -> None:
    with pytest.raises(LinkUrlError, match="not an IP address"):
        LinkUrl.parse("udpin://nohost:5", numeric_host=True)
    assert LinkUrl.parse("udpin://localhost:5", numeric_host=True).host == "localhost"


def test_mode_numbers_are_mavlink_md() -> None:
    assert (Px4Mode.OFFBOARD, Px4Mode.POSCTL, Px4Mode.AUTO_READY, Px4Mode.AUTO_TAKEOFF,
            Px4Mode.AUTO_LOITER, Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND) == (
        393216, 196608, 17039360, 33816576, 50593792, 84148224, 100925440)
    assert (CopterMode.STABILIZE, CopterMode.GUIDED, CopterMode.LOITER, CopterMode.RTL,
            CopterMode.LAND) == (0, 4, 5, 6, 9)
    for mode in Px4Mode:
        assert custom_mode_of_command(12, *px4_main_sub(mode)) == mode
    assert custom_mode_of_command(3, 4, 0) == CopterMode.GUIDED
    assert position_control_mode(12) == Px4Mode.OFFBOARD
    assert position_control_mode(3) == CopterMode.GUIDED
    assert position_control_mode(None) is None and position_control_mode(0) is None


def test_numbers_agree_with_pymavlink() -> None:
    for mid in MsgId:
        assert mavlink.mavlink_map[mid].msgname == mid.name
    for frame in Frame:
        assert getattr(mavlink, f"MAV_FRAME_{frame.name}") == frame
    assert (MASK_POSITION_YAW, MASK_POSITION) == (2552, 3576)
    assert TypeMask.POSITION == 0x7 and TypeMask.VELOCITY == 0x38


def test_tlog_round_trip_and_frame_ids(tmp_path: Path) -> None:
    mav = mavlink.MAVLink(None, 1, 191)
    frames = [bytes(mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(mav)),
              bytes(mavlink.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0
                                                         ).pack(mav))]
    assert [frame_msg_id(f) for f in frames] == [MsgId.HEARTBEAT, MsgId.COMMAND_LONG]
    assert frame_msg_id(b"\xfe\x00") is None
    tlog = TlogWriter(tmp_path / "sub" / "x.tlog")
    for k, f in enumerate(frames):
        tlog.write(f, 1_700_000_000.0 + k)
    tlog.close()
    tlog.write(frames[0])                                  # after close: ignored
    assert tlog.frames == 2
    log = mavutil.mavlink_connection(str(tlog.path))
    got = []
    while (m := log.recv_match()) is not None:
        got.append((m.get_type(), round(m._timestamp, 3)))
    assert got == [("HEARTBEAT", 1_700_000_000.0), ("COMMAND_LONG", 1_700_000_001.0)]
