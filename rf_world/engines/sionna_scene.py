"""A mission as a Sionna RT scene: every wall one planar surface with its slab thickness.

Sionna RT treats a surface as a slab of its radio material's thickness (ITU-R P.2040), so a
wall modelled as a closed box would be two slabs. Each wall piece of the plan (after the doors
are cut out, window panes included, `FloorPlanGeometry.panels`) is therefore one vertical quad
on its centre line from the floor to the ceiling; the floor (z = 0) and ceiling (z = height)
are quads over the plan, 20 cm concrete like the fast engine's. Quads of the same material and
thickness share one mesh and one ITU radio material.

`slab_groups` is pure numpy (testable without Sionna); `build_scene` makes the Sionna objects.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rf_world.geometry import MATERIALS, FloorPlanGeometry
from rf_world.mission import Antenna, Mission
from rf_world.radio.paths import FLOOR_MATERIAL, FLOOR_THICKNESS_M

__all__ = ["SlabGroup", "build_scene", "scene_of", "sionna_pattern", "slab_groups"]


@dataclass(frozen=True)
class SlabGroup:
    """Quads [n, 4, 3] (plan frame, m) of one ITU material and thickness (m)."""

    name: str
    material: str
    thickness_m: float
    quads: NDArray[np.float64]


def slab_groups(mission: Mission, geometry: FloorPlanGeometry | None = None
                ) -> list[SlabGroup]:
    """The mission's surfaces: wall pieces as vertical quads, then the floor and ceiling."""
    geo = geometry or FloorPlanGeometry(mission.floorplan)
    p = geo.panels()
    h = float(mission.floorplan.wall_height_m)
    w, length = (float(v) for v in mission.floorplan.size_m)
    walls: dict[tuple[str, float], list[list[tuple[float, float, float]]]] = {}
    for a, b, t, m in zip(p.a, p.b, p.thickness_m, p.material, strict=True):
        quad = [(a[0], a[1], 0.0), (b[0], b[1], 0.0), (b[0], b[1], h), (a[0], a[1], h)]
        walls.setdefault((MATERIALS[int(m)], float(t)), []).append(quad)
    out = [SlabGroup(f"wall-{mat}-{t * 1000:.0f}mm", mat, t, np.asarray(q, dtype=float))
           for (mat, t), q in sorted(walls.items())]
    for name, z in (("floor", 0.0), ("ceiling", h)):
        plane = [[(0.0, 0.0, z), (w, 0.0, z), (w, length, z), (0.0, length, z)]]
        out.append(SlabGroup(name, FLOOR_MATERIAL, FLOOR_THICKNESS_M,
                             np.asarray(plane, dtype=float)))
    return out


def _dr_mi() -> tuple[Any, Any]:
    """Dr.Jit and Mitsuba, untyped (their stubs depend on the variant chosen at run time)."""
    return importlib.import_module("drjit"), importlib.import_module("mitsuba")


def _mesh(name: str, quads: NDArray[np.float64]) -> Any:
    _dr, mi = _dr_mi()

    n = len(quads)
    mesh = mi.Mesh(name, vertex_count=4 * n, face_count=2 * n, has_vertex_normals=False,
                   has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    faces = np.array([[4 * i, 4 * i + 1, 4 * i + 2, 4 * i, 4 * i + 2, 4 * i + 3]
                      for i in range(n)], dtype=np.uint32)
    params["vertex_positions"] = mi.Float(quads.reshape(-1).astype(np.float32))
    params["faces"] = mi.UInt32(faces.reshape(-1))
    params.update()
    return mesh


def sionna_pattern(antenna: Antenna, polarization: str) -> Any:
    """Our antenna (omni, or the TR 38.901 element with the mission's gain, beamwidth and
    front-to-back ratio) as a Sionna antenna pattern; boresight along the local x axis."""
    from sionna.rt.antenna_pattern import PolarizedAntennaPattern

    dr, mi = _dr_mi()

    gain_dbi = float(antenna.gain_dbi)
    if antenna.pattern == "omni":
        amp = math.sqrt(10.0 ** (gain_dbi / 10.0))

        def v_pattern(theta: Any, phi: Any) -> Any:
            return mi.Complex2f(dr.full(mi.Float, amp, dr.width(theta)), 0.0)
    else:
        bw = math.radians(float(antenna.beamwidth_deg))
        fb = float(antenna.front_to_back_db)

        def v_pattern(theta: Any, phi: Any) -> Any:
            ph = phi + dr.pi
            ph -= dr.floor(ph / (2.0 * dr.pi)) * 2.0 * dr.pi
            ph -= dr.pi
            a_h = -dr.minimum(12.0 * dr.square(ph / bw), fb)
            a_v = -dr.minimum(12.0 * dr.square((theta - dr.pi / 2.0) / bw), 30.0)
            a_db = -dr.minimum(-(a_h + a_v), fb) + gain_dbi
            return mi.Complex2f(dr.sqrt(dr.power(10.0, a_db / 10.0)), 0.0)

    return PolarizedAntennaPattern(v_pattern=v_pattern, polarization=polarization)


def yaw_rad(boresight_deg: float) -> float:
    """Sionna's yaw (radians, counter-clockwise from +x) of a heading clockwise from north."""
    return math.radians(90.0 - boresight_deg)


def scene_of(groups: list[SlabGroup], *, tx_position_m: tuple[float, float, float],
             frequency_hz: float, tx_antenna: Antenna, tx_boresight_deg: float,
             tx_power_dbm: float, polarization: str) -> Any:
    """A Sionna scene of explicit slab groups with one transmitter, polarised "V" or "H"."""
    import sionna.rt as rt

    _dr, mi = _dr_mi()
    objects = []
    for g in groups:
        material = rt.ITURadioMaterial(name=f"{g.name}-mat", itu_type=g.material,
                                       thickness=g.thickness_m)
        objects.append(rt.SceneObject(mi_mesh=_mesh(g.name, g.quads), name=g.name,
                                      radio_material=material))
    scene = rt.load_scene()
    if objects:
        scene.edit(add=objects)
    scene.frequency = float(frequency_hz)
    scene.tx_array = rt.AntennaArray(antenna_pattern=sionna_pattern(tx_antenna, polarization),
                                     normalized_positions=mi.Point3f(0.0, 0.0, 0.0))
    # The receiver array is not used by radio maps (we weight arrivals ourselves).
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    x, y, z = (float(c) for c in tx_position_m)
    scene.add(rt.Transmitter("victim", position=mi.Point3f(x, y, z),
                             orientation=mi.Point3f(yaw_rad(tx_boresight_deg), 0.0, 0.0),
                             power_dbm=float(tx_power_dbm)))
    return scene


def build_scene(mission: Mission, *, polarization: str) -> Any:
    """The Sionna scene of a mission with its transmitter at the victim, polarised "V"
    (vertical) or "H" (horizontal)."""
    v = mission.victim
    vx, vy = mission.victim_xy()
    return scene_of(slab_groups(mission), tx_position_m=(vx, vy, v.height_m),
                    frequency_hz=v.frequency_hz, tx_antenna=v.antenna,
                    tx_boresight_deg=v.antenna.boresight_deg or 0.0,
                    tx_power_dbm=v.tx_power_dbm, polarization=polarization)
