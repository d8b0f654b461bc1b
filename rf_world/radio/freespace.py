"""Free-space (Friis) propagation and the found threshold derived from it."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.radio.materials import SPEED_OF_LIGHT_MPS

__all__ = ["fspl_db", "found_threshold_dbm", "friis_rss_dbm", "wavelength_m"]


def wavelength_m(frequency_hz: float) -> float:
    """Free-space wavelength (m)."""
    return SPEED_OF_LIGHT_MPS / float(frequency_hz)


def fspl_db(distance_m: ArrayLike, frequency_hz: float) -> NDArray[np.float64]:
    """Friis free-space path loss 20 log10(4 pi d / lambda) in dB (distance in metres)."""
    d = np.asarray(distance_m, dtype=float)
    return np.asarray(20.0 * np.log10(4.0 * np.pi * d / wavelength_m(frequency_hz)))


def friis_rss_dbm(tx_power_dbm: float, distance_m: ArrayLike, frequency_hz: float,
                  tx_gain_dbi: ArrayLike = 0.0, rx_gain_dbi: ArrayLike = 0.0
                  ) -> NDArray[np.float64]:
    """Received power (dBm) over free space: P_tx + G_tx + G_rx - FSPL(d)."""
    return np.asarray(tx_power_dbm + np.asarray(tx_gain_dbi) + np.asarray(rx_gain_dbi)
                      - fspl_db(distance_m, frequency_hz))


def found_threshold_dbm(tx_power_dbm: float, frequency_hz: float, found_radius_m: float) -> float:
    """RSS (dBm) at which the victim counts as found: P_tx - FSPL(found_radius_m, f).

    25 dBm at 2.4 GHz and 2 m gives -21.1 dBm (the paper's -21 dBm); at 5 GHz -27.4 dBm.
    """
    return float(tx_power_dbm - fspl_db(found_radius_m, frequency_hz))
