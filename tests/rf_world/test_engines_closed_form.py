"""Both engines against closed forms: free space is Friis, one wall costs its P.2040 slab loss.

The fast engine is evaluated at the cell centres; Sionna RT gives cell averages from rays
(unpolarised: the mean of a V and an H run), so it is compared on 2 m cells 5 m and more from
the transmitter, where a cell's average is its centre's value (within 0.1 dB), within its
Monte Carlo noise.
The Sionna cases are skipped when the extra is not installed (CI installs it).
"""

from __future__ import annotations

import numpy as np
import pytest

from rf_world.engines import sionna_available
from rf_world.mission import Antenna
from rf_world.radio import (
    AntennaPattern,
    Propagator,
    Surfaces,
    Transmitter,
    fspl_db,
    slab_transmission_loss_db,
)

F = 2.4e9
TX = (0.0, -3.0, 0.0)
Z_RX = 0.5
CELL_M = 2.0
NX, NY = 15, 8  # cells centred on x = -14..14, y = 5..19
WALL = ((-200.0, 0.0), (200.0, 0.0), 0.2, "concrete")

sionna = pytest.mark.skipif(not sionna_available(), reason="the sionna extra is not installed")


def _centres() -> np.ndarray:
    xs = (np.arange(NX) - (NX - 1) / 2) * CELL_M
    ys = 5.0 + np.arange(NY) * CELL_M
    xx, yy = np.meshgrid(xs, ys)
    return np.stack([xx, yy, np.full_like(xx, Z_RX)], axis=-1)


def _expected_dbm(with_wall: bool) -> np.ndarray:
    c = _centres()
    d = c - np.array(TX)
    dist = np.linalg.norm(d, axis=-1)
    out = 0.0 - fspl_db(dist, F)
    if with_wall:
        incidence = np.degrees(np.arccos(np.abs(d[..., 1]) / dist))
        out = out - slab_transmission_loss_db(WALL[3], WALL[2], F, incidence)
    return np.asarray(out)


def _fast_dbm(with_wall: bool) -> np.ndarray:
    walls = [WALL] if with_wall else []
    prop = Propagator(Surfaces.of(walls), Transmitter(TX, 0.0, F),
                      AntennaPattern(directional=False), reflections=2)
    c = _centres()
    return prop.rss_dbm(c.reshape(-1, 3), 0.0)[:, 0].reshape(c.shape[:2])


def _sionna_dbm(with_wall: bool) -> np.ndarray:
    from rf_world.engines.sionna_engine import SionnaSettings, radio_map
    from rf_world.engines.sionna_scene import SlabGroup, scene_of

    groups = []
    if with_wall:
        (ax, ay), (bx, by), thickness, material = WALL
        quad = [[(ax, ay, -200.0), (bx, by, -200.0), (bx, by, 200.0), (ax, ay, 200.0)]]
        groups.append(SlabGroup("wall", material, thickness, np.asarray(quad, dtype=float)))
    # A ray that meets a wall is either reflected or transmitted (drawn by their powers), so
    # few rays get through 20 cm of concrete: more rays for the wall.
    settings = SionnaSettings(rays=10_000_000 if with_wall else 2_000_000, max_depth=1)
    centre = (0.0, 5.0 + (NY - 1) * CELL_M / 2, Z_RX)
    gains = []
    for pol in ("V", "H"):
        scene = scene_of(groups, tx_position_m=TX, frequency_hz=F,
                         tx_antenna=Antenna(pattern="omni"), tx_boresight_deg=0.0,
                         tx_power_dbm=0.0, polarization=pol)
        iso, _heads = radio_map(scene, Antenna(pattern="directional"), settings, centre,
                                (NX, NY), CELL_M)
        gains.append(iso)
    return np.asarray(10.0 * np.log10(np.mean(gains, axis=0)))


@pytest.mark.parametrize("with_wall", [False, True], ids=["free-space", "one-wall"])
def test_fast_engine_closed_forms(with_wall: bool) -> None:
    np.testing.assert_allclose(_fast_dbm(with_wall), _expected_dbm(with_wall), atol=0.01)


@sionna
@pytest.mark.parametrize("with_wall", [False, True], ids=["free-space", "one-wall"])
def test_sionna_engine_closed_forms(with_wall: bool) -> None:
    got = _sionna_dbm(with_wall)
    want = _expected_dbm(with_wall)
    err = got - want
    # Cell averages of rays: unbiased over the plane, with Monte Carlo noise per cell.
    mean_ratio_db = 10 * np.log10(np.mean(10 ** (err / 10)))
    assert abs(float(mean_ratio_db)) < 0.25
    assert float(np.percentile(np.abs(err), 90)) < (1.5 if with_wall else 0.5)
