"""Antenna patterns: omni and the 3GPP TR 38.901 (Table 7.3-1) element.

Angles: azimuth phi in degrees relative to the boresight (positive clockwise seen from above,
like headings), zenith theta in degrees (0 up, 90 horizon, 180 down); the boresight is
horizontal. The directional element is
    A_h = -min(12 (phi / phi_3dB)^2, A_m)
    A_v = -min(12 ((theta - 90) / theta_3dB)^2, SLA_v)
    A   = -min(-(A_h + A_v), A_m) + G_max
with phi_3dB = theta_3dB = `beamwidth_deg` (65), A_m = `front_to_back_db` (30), SLA_v = 30 dB
and G_max = `gain_dbi` (0 dBi by default, as in the paper). `omni` is `gain_dbi` everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.mission import Antenna

__all__ = ["SLA_V_DB", "AntennaPattern", "azimuth_deg", "zenith_deg"]

SLA_V_DB = 30.0  # TR 38.901 vertical side-lobe limit


def _element_gain_db(directional: bool, gain_dbi: float, beamwidth_deg: float,
                     front_to_back_db: float, phi_deg: Any, theta_deg: Any) -> Any:
    """TR 38.901 element gain (dBi); numpy-only so numba compiles the same source for scalars."""
    if not directional:
        return gain_dbi + 0.0 * phi_deg
    phi = (phi_deg + 180.0) % 360.0 - 180.0
    a_h = -np.minimum(12.0 * (phi / beamwidth_deg) ** 2, front_to_back_db)
    a_v = -np.minimum(12.0 * ((theta_deg - 90.0) / beamwidth_deg) ** 2, SLA_V_DB)
    return -np.minimum(-(a_h + a_v), front_to_back_db) + gain_dbi


def azimuth_deg(vec: ArrayLike) -> NDArray[np.float64]:
    """Azimuth of plan-frame vectors [..., >=2] in degrees clockwise from north, in [0, 360)."""
    v = np.asarray(vec, dtype=float)
    return np.asarray(np.degrees(np.arctan2(v[..., 0], v[..., 1])) % 360.0)


def zenith_deg(vec: ArrayLike) -> NDArray[np.float64]:
    """Zenith angle of 3-D vectors [..., 3] in degrees (0 up, 90 horizontal, 180 down)."""
    v = np.asarray(vec, dtype=float)
    return np.asarray(np.degrees(np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])))


@dataclass(frozen=True)
class AntennaPattern:
    """One antenna's radiation pattern; boresight given separately (victim) or by heading (UAV)."""

    directional: bool
    gain_dbi: float = 0.0
    beamwidth_deg: float = 65.0
    front_to_back_db: float = 30.0

    @classmethod
    def from_mission(cls, antenna: Antenna) -> AntennaPattern:
        return cls(directional=antenna.pattern == "directional", gain_dbi=antenna.gain_dbi,
                   beamwidth_deg=antenna.beamwidth_deg,
                   front_to_back_db=antenna.front_to_back_db)

    @property
    def name(self) -> str:
        return "directional" if self.directional else "omni"

    def gain_db(self, phi_deg: ArrayLike, theta_deg: ArrayLike = 90.0) -> NDArray[np.float64]:
        """Gain (dBi) at azimuth `phi_deg` off boresight and zenith angle `theta_deg`."""
        phi = np.asarray(phi_deg, dtype=float)
        theta = np.asarray(theta_deg, dtype=float)
        phi, theta = np.broadcast_arrays(phi, theta)
        return np.asarray(_element_gain_db(self.directional, self.gain_dbi, self.beamwidth_deg,
                                           self.front_to_back_db, phi, theta), dtype=float)

    def gain_toward_db(self, vec: ArrayLike, boresight_deg: ArrayLike) -> NDArray[np.float64]:
        """Gain (dBi) toward 3-D direction vectors [..., 3] for a boresight azimuth (deg)."""
        v = np.asarray(vec, dtype=float)
        return self.gain_db(azimuth_deg(v) - np.asarray(boresight_deg, dtype=float),
                            zenith_deg(v))

    def as_array(self) -> NDArray[np.float64]:
        """(directional, gain_dbi, beamwidth_deg, front_to_back_db) for the numba kernel."""
        return np.array([1.0 if self.directional else 0.0, self.gain_dbi, self.beamwidth_deg,
                         self.front_to_back_db])

