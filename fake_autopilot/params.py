"""Parameters: the two personalities' tables, their wire encodings and the PARAM_* answers.

PX4 packs integer parameters bytewise into PARAM_VALUE's float (PARAM_ENCODE_BYTEWISE);
ArduPilot casts them (PARAM_ENCODE_C_CAST). A read by name that ArduPilot answers carries index
65535, as recorded; an unknown name gets no answer at all. Integer values are clamped to their
type's range on PARAM_SET; read-only ones (the `FAKE_*` counters) ignore it.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass

from fake_autopilot.protocol import Msg, ParamRequestRead, ParamSet
from sar_common.mav.ids import ParamType

__all__ = ["LIMIT_PARAMS", "NO_INDEX", "Param", "ParamStore", "copter_params", "px4_params"]

NO_INDEX = 65535
"""`param_index` of an answer to a read by name, on ArduPilot."""

_INT_FMT: dict[int, str] = {ParamType.UINT8: "<B", ParamType.INT8: "<b", ParamType.UINT16: "<H",
            ParamType.INT16: "<h", ParamType.UINT32: "<I", ParamType.INT32: "<i"}
_INT32_RANGE = (-(2 ** 31), 2 ** 31 - 1)
_INT_RANGE: dict[int, tuple[int, int]] = {ParamType.UINT8: (0, 255), ParamType.INT8: (-128, 127),
              ParamType.UINT16: (0, 65535), ParamType.INT16: (-32768, 32767),
              ParamType.UINT32: (0, 2 ** 32 - 1), ParamType.INT32: _INT32_RANGE}

LIMIT_PARAMS: dict[str, tuple[str, float]] = {
    "MPC_XY_VEL_MAX": ("speed_h_mps", 1.0),
    "MPC_XY_CRUISE": ("speed_h_mps", 1.0),
    "WPNAV_SPEED": ("speed_h_mps", 100.0),      # cm/s
    "MPC_LAND_SPEED": ("speed_down_mps", 1.0),
    "LAND_SPEED": ("speed_down_mps", 100.0),    # cm/s
}
"""Parameters that set a controller limit: name -> (`physics.Limits` field, divisor to m/s)."""


@dataclass(frozen=True)
class Param:
    """A parameter's name, default value and MAVLink type; `read_only` ones ignore PARAM_SET."""

    name: str
    default: float
    type: ParamType = ParamType.REAL32
    read_only: bool = False


_FAKE_PARAMS = (
    Param("FAKE_WALL_HITS", 0, ParamType.INT32, read_only=True),
    Param("FAKE_SP_REFUSED", 0, ParamType.INT32, read_only=True),
    Param("FAKE_BAD_FRAMES", 0, ParamType.INT32, read_only=True),
    # MAVLink 2 signing (--signing-key): frames refused, in all and per reason.
    Param("FAKE_SIG_REFUSED", 0, ParamType.INT32, read_only=True),
    Param("FAKE_SIG_NOSIG", 0, ParamType.INT32, read_only=True),
    Param("FAKE_SIG_BAD", 0, ParamType.INT32, read_only=True),
    Param("FAKE_SIG_REPLAY", 0, ParamType.INT32, read_only=True),
)


def px4_params(takeoff_alt_m: float, speed_mps: float) -> tuple[Param, ...]:
    """PX4's table, with the mission's take-off altitude and speed as defaults."""
    i32 = ParamType.INT32
    return (
        Param("MAV_SYS_ID", 1, i32, read_only=True),
        Param("MAV_COMP_ID", 1, i32, read_only=True),
        Param("SYS_AUTOSTART", 10015, i32),
        Param("MAV_TYPE", 2, i32, read_only=True),
        Param("MIS_TAKEOFF_ALT", takeoff_alt_m),
        Param("MPC_XY_CRUISE", speed_mps),
        Param("MPC_XY_VEL_MAX", speed_mps),
        Param("MPC_ACC_HOR", 2.0),
        Param("MPC_Z_VEL_MAX_UP", 1.5),
        Param("MPC_TKO_SPEED", 1.2),
        Param("MPC_LAND_SPEED", 0.7),
        Param("MPC_YAWRAUTO_MAX", 90.0),
        Param("COM_DISARM_LAND", 2.0),
        Param("COM_DISARM_PRFLT", 10.0),
        Param("COM_OF_LOSS_T", 1.0),
        Param("COM_OBL_RC_ACT", 4, i32),
        Param("COM_DL_LOSS_T", 10, i32),
        Param("NAV_DLL_ACT", 3, i32),
        Param("BAT_LOW_THR", 0.15),
        Param("BAT_CRIT_THR", 0.07),
        Param("BAT_EMERGEN_THR", 0.05),
        Param("COM_LOW_BAT_ACT", 3, i32),
        Param("RTL_RETURN_ALT", takeoff_alt_m),
        *_FAKE_PARAMS,
    )


def copter_params(takeoff_alt_m: float, speed_mps: float) -> tuple[Param, ...]:
    """ArduCopter's table (the parameters clients read), with mission-derived defaults."""
    i8, i16, i32 = ParamType.INT8, ParamType.INT16, ParamType.INT32
    return (
        Param("FORMAT_VERSION", 120, i16, read_only=True),
        Param("MAV_SYSID", 1, i16),
        Param("MAV_GCS_SYSID", 255, i16),
        Param("FRAME_CLASS", 1, i8),
        Param("FRAME_TYPE", 0, i8),
        Param("ARMING_CHECK", 1, i32),
        Param("DISARM_DELAY", 10, i8),
        Param("LAND_SPEED", 50, i16),
        Param("PILOT_TKOFF_ALT", 0),
        Param("WP_YAW_BEHAVIOR", 2, i8),
        Param("WPNAV_SPEED", speed_mps * 100),
        Param("WPNAV_SPEED_UP", 250),
        Param("WPNAV_ACCEL", 200),
        Param("GUID_TIMEOUT", 3),
        Param("GUID_OPTIONS", 0, i32),
        Param("RTL_ALT", takeoff_alt_m * 100, i32),
        Param("FS_GCS_ENABLE", 0, i8),
        Param("FS_GCS_TIMEOUT", 5),
        Param("BATT_CAPACITY", 3300, i32),
        Param("BATT_LOW_VOLT", 10.5),
        Param("BATT_CRT_VOLT", 0),
        Param("BATT_FS_LOW_ACT", 2, i8),
        Param("BATT_FS_CRT_ACT", 1, i8),
        Param("EK3_SRC1_POSXY", 3, i8),
        Param("MIS_TOTAL", 0, i16, read_only=True),
        Param("MOT_THST_HOVER", 0.35),
        Param("STAT_RUNTIME", 0, i32, read_only=True),
        *_FAKE_PARAMS,
    )


class ParamStore(dict[str, float]):
    """The values of one table, by name, and the messages that answer the PARAM_* requests.

    As a dict it is the values themselves (the autopilot reads them on every physics step and
    keeps its own counters in them); `on_change(name, value)` is called when a PARAM_SET
    changed a value.
    """

    def __init__(self, table: tuple[Param, ...], *, bytewise: bool,
                 index_on_named_read: bool,
                 on_change: Callable[[str, float], None] | None = None) -> None:
        super().__init__((q.name, float(q.default)) for q in table)
        self._types = {q.name: q.type for q in table}
        self._read_only = {q.name for q in table if q.read_only}
        self._index = {q.name: i for i, q in enumerate(table)}
        self._bytewise = bytewise
        self._index_on_named_read = index_on_named_read
        self.on_change = on_change

    # ---- wire encodings ----------------------------------------------------------------
    def encode(self, value: float, ptype: int) -> float:
        """The float that goes into PARAM_VALUE.param_value."""
        if ptype == ParamType.REAL32 or not self._bytewise:
            return float(value)
        raw = struct.pack(_INT_FMT.get(ptype, "<i"), int(value)).ljust(4, b"\0")
        return float(struct.unpack("<f", raw)[0])

    def decode(self, raw: bytes, ptype: int) -> float:
        """The value a PARAM_SET carries, from the wire float's 4 bytes."""
        as_float = float(struct.unpack("<f", raw)[0])
        if ptype == ParamType.REAL32 or not self._bytewise:
            return as_float
        fmt = _INT_FMT.get(ptype, "<i")
        return float(struct.unpack(fmt, raw[:struct.calcsize(fmt)])[0])

    # ---- answers -----------------------------------------------------------------------
    def value_msg(self, name: str, index: int | None = None) -> Msg:
        """PARAM_VALUE of `name` (`index` None: its place in the table)."""
        ptype = self._types[name]
        return Msg("PARAM_VALUE", {
            "param_id": name, "param_value": self.encode(self[name], ptype),
            "param_type": int(ptype), "param_count": len(self),
            "param_index": self._index[name] if index is None else index})

    def _named_index(self, name: str) -> int:
        return NO_INDEX if self._index_on_named_read else self._index[name]

    def read(self, m: ParamRequestRead) -> Msg | None:
        """The answer to PARAM_REQUEST_READ (None: no such parameter, and no answer)."""
        if m.param_index >= 0:
            names = list(self)
            if m.param_index < len(names):
                return self.value_msg(names[m.param_index], m.param_index)
            return None
        if m.param_id not in self:
            return None
        return self.value_msg(m.param_id, self._named_index(m.param_id))

    def listing(self) -> list[Msg]:
        """PARAM_REQUEST_LIST: every value, with consistent count and index."""
        return [self.value_msg(name, i) for i, name in enumerate(self)]

    def set(self, m: ParamSet) -> Msg | None:
        """Apply PARAM_SET; the PARAM_VALUE that answers it (None: no such parameter)."""
        name = m.param_id
        if name not in self:
            return None
        ptype = self._types[name]
        value = self.decode(m.raw, m.param_type if m.param_type else ptype)
        if name not in self._read_only and math.isfinite(value):
            if ptype != ParamType.REAL32:
                lo, hi = _INT_RANGE.get(ptype, _INT32_RANGE)
                value = float(max(lo, min(hi, int(value))))
            self[name] = value
            if self.on_change is not None:
                self.on_change(name, value)
        return self.value_msg(name, self._named_index(name))
