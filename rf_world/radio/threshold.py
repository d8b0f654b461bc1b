"""The found threshold: the RSS level of the stop rule (docs/DESIGN.md section 4.5).

`search.found_threshold_dbm` overrides it. Otherwise `search.found_rule` derives it:
- `ring` (the default): the reading the mission's receiver gets at its best heading in free
  space (walls removed) at horizontal distance `found_radius_m` from the victim, with the
  mission's heights, transmit power, frequency and both antennas on the 3-D geometry; the
  median over `RING_POINTS` points on that circle when the victim's antenna is directional.
  Omni antennas at equal heights give P_tx - FSPL(found_radius_m) exactly.
- `paper`: P_tx - FSPL(found_radius_m) whatever the antennas and heights (the paper's rule,
  kept so its reproduction stays bit-for-bit).
"""

from __future__ import annotations

import numpy as np

from rf_world.mission import Mission
from rf_world.radio.antennas import AntennaPattern, zenith_deg
from rf_world.radio.freespace import found_threshold_dbm as paper_threshold_dbm
from rf_world.radio.freespace import friis_rss_dbm

__all__ = ["RING_POINTS", "found_threshold_dbm", "ring_threshold_dbm", "search_threshold_dbm"]

RING_POINTS = 72  # points on the found circle when the victim's antenna is directional


def ring_threshold_dbm(mission: Mission) -> float:
    """The `ring` rule's threshold (dBm) of a mission (see the module docstring)."""
    v = mission.victim
    r = float(mission.search.found_radius_m)
    tx = AntennaPattern.from_mission(v.antenna)
    rx = AntennaPattern.from_mission(mission.uav.receiver.antenna)
    n = RING_POINTS if tx.directional else 1
    az = np.radians(np.arange(n) * 360.0 / n)
    # Departure: victim -> drone; the drone at the victim's horizontal distance r.
    dep = np.column_stack([r * np.sin(az), r * np.cos(az),
                           np.full(n, mission.uav.altitude_m - v.height_m)])
    g_tx = tx.gain_toward_db(dep, v.antenna.boresight_deg or 0.0)
    # Best heading: the receiver's boresight points at the victim in azimuth (the element's
    # gain peaks at zero azimuth offset for any zenith angle); arrival is drone -> victim.
    g_rx = rx.gain_db(0.0, zenith_deg(-dep))
    rss = friis_rss_dbm(v.tx_power_dbm, np.linalg.norm(dep, axis=1), v.frequency_hz,
                        g_tx, g_rx)
    return float(rss[0]) if n == 1 else float(np.median(rss))


def found_threshold_dbm(mission: Mission) -> float:
    """The mission's found threshold (dBm): the override, else the `found_rule`'s value."""
    s = mission.search
    if s.found_threshold_dbm is not None:
        return float(s.found_threshold_dbm)
    if s.found_rule == "paper":
        v = mission.victim
        return paper_threshold_dbm(v.tx_power_dbm, v.frequency_hz, s.found_radius_m)
    return ring_threshold_dbm(mission)


def search_threshold_dbm(mission: Mission) -> float:
    """The level a searcher for an unknown victim stops at (dBm): the override, else the ring
    rule, even where the mission keeps the paper's rule for the reproduction of its cell
    policy (the paper's -21 dBm is not reached behind a directional phone)."""
    if mission.search.found_threshold_dbm is not None:
        return float(mission.search.found_threshold_dbm)
    return ring_threshold_dbm(mission)
