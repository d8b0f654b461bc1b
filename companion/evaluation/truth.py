"""The truth a search is judged in: one victim, one building, one realisation of the radio.

`TruthWorld` is what the evaluation and the benchmark fly a `Searcher` against (docs/DESIGN.md
section 9.2). It holds what no searcher may see:

- the victim's position, and the deterministic mean RSS map for a victim there (rf_world's
  `map_for` on the mission with the victim moved, shadowing off, cached on disk by rf_world;
  the `fast` engine or Sionna RT through rf_world's engine option);
- the world's random draws: one spatially correlated shadowing field realised from the world
  seed (`ShadowingField`), and fading and receiver noise drawn per reading from the generator
  the caller passes. `WorldDraw` holds their settings: the mission's `radio` section unless
  overridden, so that one mission can be judged clean and noisy;
- the receiver's sensitivity: below it a reading is None (no signal, docs/DESIGN.md section 4);
- `true_found`: the free cells within `search.found_radius_m` (horizontal) of the victim,
  where declaring the victim found counts as a success. Judged on the truth, never on the
  threshold.

A reading at a navigation cell and heading is the local mean (mean + shadowing) of the cell
centre at the map's layer for that heading (8 in action order for a directional receiver, one
for omni), faded and with noise. This module imports nothing of the flight.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from companion.search.levels import found_threshold
from companion.search.plan import KnownPlan
from rf_world.mission import Mission
from rf_world.radio.stochastic import ShadowingField, sample_rss_dbm

__all__ = ["UNMASKED_DBM", "TruthMap", "TruthWorld", "WorldDraw",
           "mean_mission"]

UNMASKED_DBM = -400.0
"""The mean map's receiver sensitivity: no cell of it reads as "no signal"."""

Fading = Literal["none", "rician", "rayleigh"]


@dataclass(frozen=True)
class WorldDraw:
    """The settings of the world's random part (the truth's, not a searcher's model)."""

    sigma_db: float = 0.0
    """shadowing standard deviation (dB), one field per world"""
    corr_m: float = 6.0
    """shadowing correlation length (m)"""
    fading: Fading = "none"
    """small-scale fading per reading: none, rician or rayleigh"""
    rician_k_db: float = 6.0
    """Rician K factor (dB)"""
    noise_db: float = 0.0
    """receiver measurement noise, std (dB), per reading"""

    def __post_init__(self) -> None:
        if self.sigma_db < 0 or self.corr_m <= 0 or self.noise_db < 0:
            raise ValueError(f"world draws: sigma_db and noise_db must be >= 0 and corr_m > 0, "
                             f"got {self.sigma_db}, {self.noise_db}, {self.corr_m}")
        if self.fading not in ("none", "rician", "rayleigh"):
            raise ValueError(f"world draws: fading must be none, rician or rayleigh, "
                             f"got {self.fading!r}")

    @classmethod
    def of(cls, mission: Mission, *, sigma_db: float | None = None,
           corr_m: float | None = None, fading: str | None = None,
           rician_k_db: float | None = None, noise_db: float | None = None) -> WorldDraw:
        """The mission's `radio` draws with the given overrides (None: the mission's).

        A Rician K given without a fading kind means Rician fading."""
        r = mission.radio
        if fading is None and rician_k_db is not None:
            fading = "rician"
        return cls(sigma_db=r.shadowing.sigma_db if sigma_db is None else float(sigma_db),
                   corr_m=r.shadowing.corr_m if corr_m is None else float(corr_m),
                   fading=(fading or r.fading),  # type: ignore[arg-type]
                   rician_k_db=r.rician_k_db if rician_k_db is None else float(rician_k_db),
                   noise_db=r.noise_db if noise_db is None else float(noise_db))

    @property
    def clean(self) -> bool:
        return self.sigma_db == 0 and self.fading == "none" and self.noise_db == 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def mean_mission(mission: Mission, victim_xy: tuple[float, float]) -> Mission:
    """`mission` with the victim at `victim_xy` and its random part off: the deterministic
    mean map's mission (one rf_world cache entry per victim position, whatever the draws)."""
    changes: dict[str, Any] = {
        "victim": {"position": (float(victim_xy[0]), float(victim_xy[1]))},
        "radio": {"shadowing": {"sigma_db": 0.0, "corr_m": 6.0}, "fading": "none",
                  "rician_k_db": 6.0, "noise_db": 0.0, "seed": 0}}
    # The map unmasked: the sensitivity applies to the reading, after shadowing and fading.
    changes["uav"] = {"receiver": {"sensitivity_dbm": UNMASKED_DBM}}
    return mission.with_changes(**changes)


@dataclass(frozen=True, eq=False)
class TruthMap:
    """The world's local-mean map as an `RssMapLike` (what the cell oracle is trained on)."""

    rss_dbm: NDArray[np.float32]  # [H, ny, nx]
    found: NDArray[np.bool_]  # [ny, nx]
    free: NDArray[np.bool_]  # [ny, nx]
    threshold_dbm: float


class TruthWorld:
    """One victim in one building under one realisation of the radio (module docstring)."""

    def __init__(self, *, mission: Mission, victim_xy: tuple[float, float],
                 world_seed: int | tuple[int, ...], engine: str = "fast",
                 draw: WorldDraw | None = None, engine_settings: Any = None,
                 cache_dir: Any = None, plan: KnownPlan | None = None) -> None:
        from rf_world.maps import map_for  # heavy: the radio model

        self.victim_xy = (float(victim_xy[0]), float(victim_xy[1]))
        self.mission = mission.with_changes(victim={"position": self.victim_xy})
        self.plan = plan or KnownPlan.of(mission)
        self.draw = draw or WorldDraw.of(mission)
        self.engine = engine
        self.world_seed = world_seed
        rss_map = map_for(mean_mission(mission, self.victim_xy), cache_dir, engine=engine,
                          engine_settings=engine_settings)
        mean = np.asarray(rss_map.rss_dbm, dtype=np.float64)
        if mean.shape[1:] != self.plan.grid.shape:
            raise ValueError(f"RSS map shape {mean.shape} does not fit the plan's grid "
                             f"{self.plan.grid.shape}")
        self.mean_dbm = mean.reshape(mean.shape[0], -1)  # [H, S]
        shadow = np.zeros(self.plan.n_cells)
        if self.draw.sigma_db > 0:
            field = ShadowingField(mission.floorplan.size_m, self.draw.sigma_db,
                                   self.draw.corr_m, np.random.default_rng(world_seed))
            shadow = field(self.plan.xy)
        self.shadowing_db = shadow  # [S]
        self.local_mean_dbm = self.mean_dbm + shadow[None, :]  # [H, S]
        self.threshold_dbm = found_threshold(self.plan.world)  # compiled once, for the plan
        self.sensitivity_dbm = mission.uav.receiver.sensitivity_dbm
        d = np.hypot(*(self.plan.xy - np.array(self.victim_xy)).T)
        self.true_found: NDArray[np.bool_] = (
            (d <= mission.search.found_radius_m + 1e-9) & self.plan.free)  # [S]

    @property
    def n_headings(self) -> int:
        return int(self.mean_dbm.shape[0])

    def layer(self, heading_deg: float) -> int:
        """The map layer of a heading: the nearest of the eight (omni: the one layer)."""
        if self.n_headings == 1:
            return 0
        return int(math.floor(heading_deg / 45.0 + 0.5)) % 8

    def reading(self, cell: int, heading_deg: float, rng: np.random.Generator) -> float | None:
        """One reading (dBm) at `cell`'s centre facing `heading_deg`: local mean, fading and
        noise drawn from `rng`; None below the receiver's sensitivity."""
        mean = self.local_mean_dbm[self.layer(heading_deg), cell]
        d = self.draw
        v = float(sample_rss_dbm(np.array([mean]), rng, fading=d.fading,
                                 rician_k_db=d.rician_k_db, noise_db=d.noise_db)[0])
        return None if not math.isfinite(v) or v < self.sensitivity_dbm else v

    @cached_property
    def shortest_m(self) -> NDArray[np.float64]:
        """[S] shortest allowed path (m) from every cell to the nearest truly-found cell."""
        return self.plan.path_m(self.true_found)

    def truth_map(self) -> TruthMap:
        """The local-mean map (mean + this world's shadowing), `found` by the threshold; no
        signal (below the sensitivity) reads as the sensitivity level, as in training."""
        ny, nx = self.plan.grid.shape
        local = np.nan_to_num(self.local_mean_dbm, nan=self.sensitivity_dbm)
        rss = np.maximum(local, self.sensitivity_dbm).reshape(-1, ny, nx).astype(np.float32)
        free = self.plan.free.reshape(ny, nx)
        found = (rss.max(axis=0) >= self.threshold_dbm) & free
        return TruthMap(rss_dbm=rss, found=found, free=free, threshold_dbm=self.threshold_dbm)
