"""Antenna patterns: omni and the TR 38.901 element at boresight, 90 degrees and the back."""

from __future__ import annotations

import numpy as np
import pytest

from rf_world.radio import AntennaPattern, azimuth_deg, zenith_deg

DIRECTIONAL = AntennaPattern(directional=True)


def test_omni_is_its_gain_everywhere() -> None:
    omni = AntennaPattern(directional=False, gain_dbi=2.0)
    phi, theta = np.meshgrid(np.linspace(-180, 180, 13), np.linspace(0, 180, 7))
    np.testing.assert_allclose(omni.gain_db(phi, theta), 2.0)


@pytest.mark.parametrize(("phi", "expected"), [
    (0.0, 0.0),                        # boresight: the peak gain
    (32.5, -3.0),                      # half the 65 degree beamwidth: -3 dB
    (-32.5, -3.0),
    (90.0, -12 * (90 / 65) ** 2),      # -23.0 dB at the side
    (-90.0, -12 * (90 / 65) ** 2),
    (180.0, -30.0),                    # the 30 dB front-to-back ratio
    (-180.0, -30.0),
    (360.0, 0.0),                      # angles wrap
])
def test_tr38901_horizontal_cut(phi: float, expected: float) -> None:
    assert float(DIRECTIONAL.gain_db(phi, 90.0)) == pytest.approx(expected, abs=1e-9)


def test_tr38901_vertical_cut_and_caps() -> None:
    assert float(DIRECTIONAL.gain_db(0.0, 90 - 32.5)) == pytest.approx(-3.0)
    assert float(DIRECTIONAL.gain_db(0.0, 0.0)) == pytest.approx(-12 * (90 / 65) ** 2)
    # Side and up together would be -46 dB: the element is capped at the front-to-back ratio.
    assert float(DIRECTIONAL.gain_db(90.0, 0.0)) == pytest.approx(-30.0)


def test_peak_gain_shifts_the_whole_pattern() -> None:
    ant = AntennaPattern(directional=True, gain_dbi=8.0)
    np.testing.assert_allclose(ant.gain_db([0.0, 90.0, 180.0]),
                               [8.0, 8.0 - 12 * (90 / 65) ** 2, 8.0 - 30.0])


def test_direction_conventions() -> None:
    east, north, west = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]
    np.testing.assert_allclose(azimuth_deg([east, north, west]), [90.0, 0.0, 270.0])
    np.testing.assert_allclose(zenith_deg([[0, 0, 1.0], east, [0, 0, -1.0]]), [0.0, 90.0, 180.0])
    # An antenna with boresight 90 (east) sees an eastward direction at its peak.
    assert float(DIRECTIONAL.gain_toward_db(east, 90.0)) == pytest.approx(0.0)
    assert float(DIRECTIONAL.gain_toward_db(west, 90.0)) == pytest.approx(-30.0)
