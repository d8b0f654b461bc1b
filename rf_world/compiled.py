"""A mission compiled once: geometry, surfaces, transmitter, antennas, thresholds and grid.

`compile_mission(mission)` derives every piece the simulation and the searchers need from the
parsed mission, once; downstream code takes the `CompiledMission` and reads its parts instead
of handing the raw mission on and deriving them again in every module. The victim's position
is optional (a flight's plan never has it): `phone` then stands at (0, 0), `scene()` refuses
it, and `transmitter_at` places the same phone anywhere (the plan model's candidate victims).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.geometry import FloorPlanGeometry
from rf_world.grid import SearchGrid
from rf_world.mission import Mission
from rf_world.radio.antennas import AntennaPattern
from rf_world.radio.paths import Propagator, Surfaces, Transmitter
from rf_world.radio.scene import RadioScene
from rf_world.radio.threshold import found_threshold_dbm, search_threshold_dbm

__all__ = ["CompiledMission", "compile_mission"]


@dataclass(frozen=True, eq=False)
class CompiledMission:
    """One mission's derived parts (see the module docstring); build with `compile_mission`."""

    mission: Mission
    geometry: FloorPlanGeometry
    surfaces: Surfaces
    rx_antenna: AntennaPattern
    phone: Transmitter
    """The victim's phone at the mission's position, or at (0, 0) where it has none."""
    grid: SearchGrid
    threshold_dbm: float
    """The mission's found threshold (`search.found_rule`, or the override)."""
    search_threshold_dbm: float
    """The level a searcher for an unknown victim stops at: the override, else the ring rule
    even where the mission keeps the paper's rule for the reproduction."""

    def transmitter_at(self, xy: tuple[float, float]) -> Transmitter:
        """The mission's phone (power, band, antenna, height) placed at plan `xy` metres."""
        return dataclasses.replace(
            self.phone, position_m=(float(xy[0]), float(xy[1]), self.phone.position_m[2]))

    def phone_mean_rss_dbm(self, xy: tuple[float, float], points_xyz: ArrayLike,
                           headings_deg: ArrayLike, *, reflections: int | None = None
                           ) -> NDArray[np.float64]:
        """Deterministic RSS (dBm) [N, H] of the mission's phone placed at `xy`: what
        `scene(transmitter=transmitter_at(xy)).mean_rss_dbm` gives, without a scene."""
        order = self.mission.radio.reflections if reflections is None else int(reflections)
        prop = Propagator(self.surfaces, self.transmitter_at(xy), self.rx_antenna,
                          reflections=order,
                          combine=self.mission.radio.combine)
        return prop.rss_dbm(points_xyz, headings_deg)

    def scene(self, *, transmitter: Transmitter | None = None, reflections: int | None = None,
              parallel: bool = False) -> RadioScene:
        """The radio model with these parts (default: the mission's phone where the mission
        places it, and its order). `MissionError` for the default phone of a mission that has
        no victim position."""
        if transmitter is None:
            self.mission.victim_xy()  # raises, naming victim.position, when there is none
            transmitter = self.phone
        return RadioScene(self.mission, reflections=reflections, geometry=self.geometry,
                          parallel=parallel, surfaces=self.surfaces, transmitter=transmitter,
                          rx_antenna=self.rx_antenna, threshold_dbm=self.threshold_dbm)


def compile_mission(mission: Mission) -> CompiledMission:
    """Derive every part of `mission` once (see the module docstring)."""
    geometry = FloorPlanGeometry(mission.floorplan)
    v = mission.victim
    phone = Transmitter.of_victim(v, v.position if v.position is not None else (0.0, 0.0))
    threshold = found_threshold_dbm(mission)
    s = mission.search
    # Where the mission's own rule is the searchers' (the ring rule or an override), once.
    same = s.found_threshold_dbm is not None or s.found_rule == "ring"
    search_threshold = threshold if same else search_threshold_dbm(mission)
    return CompiledMission(
        mission=mission, geometry=geometry,
        surfaces=Surfaces.of_plan(geometry, mission.floorplan.size_m,
                                  mission.floorplan.wall_height_m),
        rx_antenna=AntennaPattern.from_mission(mission.uav.receiver.antenna), phone=phone,
        grid=SearchGrid(mission, geometry), threshold_dbm=threshold,
        search_threshold_dbm=search_threshold)
