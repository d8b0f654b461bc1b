"""`RadioScene`: the whole radio model of one mission, built once and evaluated many times."""

from __future__ import annotations

from functools import cached_property, lru_cache
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission
from rf_world.radio.antennas import AntennaPattern
from rf_world.radio.paths import Path, Propagator, Surfaces, Transmitter
from rf_world.radio.stochastic import ShadowingField, sample_rss_dbm
from rf_world.radio.threshold import found_threshold_dbm
from sar_common.fingerprint import source_fingerprint

__all__ = ["MODEL_VERSION", "RadioScene", "rss_dbm", "scene_for"]



def _model_fingerprint() -> str:
    """Fingerprint of the radio model's source and the map builder: what a map depends on.

    A hand-bumped version string was forgotten once and served maps up to 19 dB stale; keying
    the cache on the code itself makes any change to the physics recompute the maps.
    """
    here = FilePath(__file__).resolve().parent
    return source_fingerprint([*here.glob("*.py"), here.parent / "maps.py",
                               here.parent / "geometry.py"])


# Cached maps carry it and are recomputed on a mismatch.
MODEL_VERSION = f"rf-1-{_model_fingerprint()}"


class RadioScene:
    """The radio model of a mission: walls, victim transmitter, receiver antenna, randomness.

    `reflections` and `combine` default to the mission's `radio` section; `parallel` runs
    large batches on numba threads (see `Propagator`). The parts a compiled mission already
    holds (`rf_world.compiled`: geometry, surfaces, transmitter, receiver antenna, threshold)
    are taken as given instead of derived again.
    """

    def __init__(self, mission: Mission, *, reflections: int | None = None,
                 combine: str | None = None,
                 geometry: FloorPlanGeometry | None = None, parallel: bool = False,
                 surfaces: Surfaces | None = None, transmitter: Transmitter | None = None,
                 rx_antenna: AntennaPattern | None = None,
                 threshold_dbm: float | None = None) -> None:
        self.mission = mission
        radio = mission.radio
        self.reflections = radio.reflections if reflections is None else int(reflections)
        self.combine = radio.combine if combine is None else combine
        self.geometry = geometry or FloorPlanGeometry(mission.floorplan)
        self.surfaces = surfaces or Surfaces.from_mission(mission, self.geometry)
        self.transmitter = transmitter or Transmitter.from_mission(mission)
        self.rx_antenna = rx_antenna or AntennaPattern.from_mission(
            mission.uav.receiver.antenna)
        self.propagator = Propagator(self.surfaces, self.transmitter, self.rx_antenna,
                                     reflections=self.reflections,
                                     combine=self.combine,  # type: ignore[arg-type]
                                     parallel=parallel)
        self.threshold_dbm = found_threshold_dbm(mission) if threshold_dbm is None \
            else threshold_dbm

    @cached_property
    def shadowing(self) -> ShadowingField | None:
        """The mission's shadowing field (seeded by `radio.seed`), None when sigma is 0."""
        sh = self.mission.radio.shadowing
        if sh.sigma_db <= 0:
            return None
        return ShadowingField(self.mission.floorplan.size_m, sh.sigma_db, sh.corr_m,
                              np.random.default_rng(self.mission.radio.seed))

    def mean_rss_dbm(self, points_xyz: ArrayLike, headings_deg: ArrayLike) -> NDArray[np.float64]:
        """Deterministic RSS (dBm) [N, H]: paths, walls, antennas; no shadowing or fading."""
        return self.propagator.rss_dbm(points_xyz, headings_deg)

    def shadowing_db(self, points_xyz: ArrayLike) -> NDArray[np.float64]:
        """The mission's shadowing (dB) at points [N, 2 or 3]; zeros when sigma is 0."""
        p = np.asarray(points_xyz, dtype=float)
        p = p.reshape(-1, p.shape[-1]) if p.ndim else p.reshape(1, 1)
        field = self.shadowing
        return np.zeros(p.shape[0]) if field is None else field(p)

    def local_mean_dbm(self, points_xyz: ArrayLike, headings_deg: ArrayLike
                       ) -> NDArray[np.float64]:
        """Deterministic RSS plus the mission's shadowing field (what a map holds) [N, H]."""
        mean = self.mean_rss_dbm(points_xyz, headings_deg)
        return mean + self.shadowing_db(points_xyz)[:, None]

    def rss_dbm(self, points_xyz: ArrayLike, headings_deg: ArrayLike | float, *,
                rng: np.random.Generator | None = None,
                include_random: bool = True) -> NDArray[np.float64]:
        """RSS (dBm) at exact points [N, 3] and headings (deg clockwise from north).

        With an `rng` and `include_random`: the mission's shadowing field, then fading and
        receiver noise drawn from `rng` (one sample per entry). Otherwise deterministic.
        Headings scalar or [N] give [N]; headings [N, H] give [N, H].
        """
        squeeze = np.ndim(headings_deg) < 2
        if rng is None or not include_random:
            out = self.mean_rss_dbm(points_xyz, headings_deg)
        else:
            radio = self.mission.radio
            out = sample_rss_dbm(self.local_mean_dbm(points_xyz, headings_deg), rng,
                                 fading=radio.fading, rician_k_db=radio.rician_k_db,
                                 noise_db=radio.noise_db)
        return out[:, 0] if squeeze else out

    def trace(self, point_xyz: ArrayLike) -> list[Path]:
        """The propagation paths at one point (receiver antenna excluded)."""
        return self.propagator.trace(point_xyz)

    def settings(self) -> dict[str, Any]:
        """Model settings for map metadata."""
        r = self.mission.radio
        v = self.mission.victim
        return {
            "model_version": MODEL_VERSION,
            "frequency_hz": v.frequency_hz,
            "tx_power_dbm": v.tx_power_dbm,
            "tx_antenna": v.antenna.pattern,
            "tx_boresight_deg": self.transmitter.boresight_deg,
            "rx_antenna": self.rx_antenna.name,
            "reflections": self.reflections,
            "combine": self.combine,
            "shadowing_sigma_db": r.shadowing.sigma_db,
            "shadowing_corr_m": r.shadowing.corr_m,
            "seed": r.seed,
            "floor_ceiling": f"{self.surfaces.slab_material} {self.surfaces.slab_thickness_m} m",
            "threshold_dbm": self.threshold_dbm,
            "found_rule": ("override" if self.mission.search.found_threshold_dbm is not None
                           else self.mission.search.found_rule),
            "sensitivity_dbm": self.mission.uav.receiver.sensitivity_dbm,
        }


@lru_cache(maxsize=16)
def scene_for(mission: Mission) -> RadioScene:
    """The `RadioScene` of a mission, built once per distinct mission."""
    return RadioScene(mission)


def rss_dbm(mission: Mission, points_xyz: ArrayLike, headings_deg: ArrayLike | float, *,
            rng: np.random.Generator | None = None,
            include_random: bool = True) -> NDArray[np.float64]:
    """RSS (dBm) [N] at exact points [N, 3] and drone headings [N] or scalar (deg).

    Deterministic when `rng` is None or `include_random` is False; otherwise the mission's
    shadowing field plus fading and receiver noise drawn from `rng`.
    """
    return scene_for(mission).rss_dbm(points_xyz, headings_deg, rng=rng,
                                      include_random=include_random)
