"""Indoor radio propagation: P.2040 walls, image-method reflections, antennas, randomness.

Public front: `rss_dbm(mission, points, headings, rng=...)` for exact poses, `RadioScene` for
repeated evaluation, `found_threshold_dbm`, and the building blocks below for studies and tests.
"""

from rf_world.radio.antennas import AntennaPattern, azimuth_deg, zenith_deg
from rf_world.radio.freespace import friis_rss_dbm, fspl_db, wavelength_m
from rf_world.radio.materials import (
    P2040_TABLE,
    complex_permittivity,
    conductivity_s_per_m,
    relative_permittivity,
    slab_coefficients,
    slab_reflection_loss_db,
    slab_transmission_loss_db,
)
from rf_world.radio.paths import Path, Propagator, Surfaces, Transmitter, path_gain, trace_paths
from rf_world.radio.scene import MODEL_VERSION, RadioScene, rss_dbm, scene_for
from rf_world.radio.stochastic import ShadowingField, fading_power_gain, sample_rss_dbm
from rf_world.radio.threshold import found_threshold_dbm

__all__ = [
    "MODEL_VERSION",
    "P2040_TABLE",
    "AntennaPattern",
    "Path",
    "Propagator",
    "RadioScene",
    "ShadowingField",
    "Surfaces",
    "Transmitter",
    "azimuth_deg",
    "complex_permittivity",
    "conductivity_s_per_m",
    "fading_power_gain",
    "found_threshold_dbm",
    "friis_rss_dbm",
    "fspl_db",
    "path_gain",
    "relative_permittivity",
    "rss_dbm",
    "sample_rss_dbm",
    "scene_for",
    "slab_coefficients",
    "slab_reflection_loss_db",
    "slab_transmission_loss_db",
    "trace_paths",
    "wavelength_m",
    "zenith_deg",
]
