"""The Sionna RT engine: a mission's deterministic local mean from a Sionna radio map.

Sionna's `RadioMapSolver` launches rays from the transmitter (shoot and bounce: specular
reflections and transmissions through every slab, up to `max_depth` interactions) and
averages the power crossing each cell of a measurement plane at the drone's altitude; the
plane's cells are the mission's grid cells. That average is for an isotropic receiver. For a
directional receiver we weight every ray crossing a cell by our receiver pattern (TR 38.901,
the mission's parameters) at its angle of arrival, for each of the 8 headings, in 8 more maps
filled by the same rays: `_HeadingMaps` wraps the solver's map so that each crossing is also
added, with its field scaled by the root of the pattern gain, to one map per heading.

That wrapping goes through two private methods of Sionna RT 2.2's solver (`_shoot_and_bounce`
and `_evaluate_first_order_diffraction`, which receive the map) and its map's private tensor;
the extra pins `sionna-rt` to 2.2.x for that reason.

Cells no ray reached hold no power (-inf dBm); more rays fill them. Results are cached per
mission geometry, radio, grid, settings and engine version (`raw_cache_path`).
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import importlib
import json
import math
import os
import time
import uuid
from dataclasses import asdict, dataclass
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rf_world.grid import HEADINGS_DEG, GridSpec
from rf_world.mission import Antenna, Mission
from sar_common.fingerprint import source_fingerprint

__all__ = ["SionnaResult", "SionnaSettings", "grid_mean_dbm", "radio_map", "raw_cache_path",
           "result_for", "solve"]

NEAR_M = 1.5  # m: cells this close to the victim hold a refined value (see `solve`)
_SUB = 5  # fine cells per coarse cell side (odd: one is centred on the coarse centre)
_SOURCES = [Path(__file__).resolve(), Path(__file__).resolve().with_name("sionna_scene.py")]


@dataclass(frozen=True)
class SionnaSettings:
    """How Sionna RT computes a map."""

    rays: int = 4_000_000
    """Rays launched per map and polarisation (`bench/bench_fidelity.py` uses 1e7)."""
    max_depth: int = 6
    """Interactions per ray: reflections and transmissions through slabs."""
    diffraction: bool = False
    """First-order diffraction at wedges and free wall edges (slower)."""
    polarization: str = "VH"
    """'VH': mean of a vertically and a horizontally polarised transmitter (an unpolarised
    source, as the fast engine assumes; twice the rays); 'V': vertical only."""
    seed: int = 42
    """Seed of the ray sampler."""

    def __post_init__(self) -> None:
        if self.rays < 1 or self.max_depth < 0 or self.polarization not in ("V", "VH"):
            raise ValueError(f"bad Sionna settings: {self}")

    def to_meta(self) -> dict[str, Any]:
        return {**asdict(self), "sionna_rt": version("sionna-rt")}

    def key(self) -> str:
        """What a cached result depends on besides the mission: settings and code."""
        blob = json.dumps({**self.to_meta(), "code": source_fingerprint(_SOURCES)},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SionnaResult:
    """Linear path gains on the grid: isotropic receiver `iso` [ny, nx] and the directional
    receiver at the 8 headings `headings` [8, ny, nx]; transmitter antenna included."""

    iso: NDArray[np.float64]
    headings: NDArray[np.float64]
    wall_s: float


def _rx_gain(k_world: Any, heading_deg: float, antenna: Antenna) -> Any:
    """Linear TR 38.901 gain of the receiver at `heading_deg` for rays travelling along
    `k_world` (the angle of arrival is -k): the same element as `rf_world.radio.antennas`."""
    dr = importlib.import_module("drjit")
    az = dr.atan2(-k_world.x, -k_world.y) * (180.0 / math.pi)
    zen = dr.acos(dr.clip(-k_world.z, -1.0, 1.0)) * (180.0 / math.pi)
    phi = az - heading_deg + 180.0
    phi = phi - dr.floor(phi / 360.0) * 360.0 - 180.0
    bw = float(antenna.beamwidth_deg)
    fb = float(antenna.front_to_back_db)
    a_h = -dr.minimum(12.0 * dr.square(phi / bw), fb)
    a_v = -dr.minimum(12.0 * dr.square((zen - 90.0) / bw), 30.0)
    a_db = -dr.minimum(-(a_h + a_v), fb) + float(antenna.gain_dbi)
    return dr.power(10.0, a_db / 10.0)


def _heading_maps_class() -> Any:
    """`_HeadingMaps` and `_HeadingSolver`, defined once Sionna is imported."""
    from sionna.rt import RadioMapSolver
    from sionna.rt.radio_map_solvers.planar_radio_map import PlanarRadioMap

    class _HeadingMaps(PlanarRadioMap):
        """The solver's map plus one map per heading that the same crossings fill, weighted."""

        @classmethod
        def wrap(cls, base: Any, antenna: Antenna) -> Any:
            dr, mi = importlib.import_module("drjit"), importlib.import_module("mitsuba")
            obj = cls.__new__(cls)
            obj.__dict__.update(base.__dict__)  # shares the base map's tensor
            obj.antenna = antenna
            obj.layers = []
            for _ in HEADINGS_DEG:
                layer = copy.copy(base)
                layer._pathgain_map = dr.zeros(mi.TensorXf, dr.shape(base._pathgain_map))
                obj.layers.append(layer)
            return obj

        def add_paths(self, e_fields: Any, array_w: Any, si: Any, k_world: Any,
                      *args: Any, **kwargs: Any) -> None:
            dr = importlib.import_module("drjit")
            super().add_paths(e_fields, array_w, si, k_world, *args, **kwargs)
            for layer, heading in zip(self.layers, HEADINGS_DEG, strict=True):
                amp = dr.sqrt(_rx_gain(k_world, float(heading), self.antenna))
                layer.add_paths([e * amp for e in e_fields], array_w, si, k_world, *args,
                                **kwargs)

    class _HeadingSolver(RadioMapSolver):
        def __init__(self, antenna: Antenna) -> None:
            super().__init__()
            self.antenna = antenna
            self.maps: Any = None

        def _shoot_and_bounce(self, scene: Any, radio_map: Any, *args: Any, **kw: Any) -> Any:
            self.maps = _HeadingMaps.wrap(radio_map, self.antenna)
            return super()._shoot_and_bounce(scene, self.maps, *args, **kw)

        def _evaluate_first_order_diffraction(self, scene: Any, radio_map: Any, *args: Any,
                                              **kw: Any) -> Any:
            return super()._evaluate_first_order_diffraction(scene, self.maps, *args, **kw)

    return _HeadingSolver


def _directional(antenna: Antenna) -> Antenna:
    """The receiver's directional element (its parameters; the pattern forced directional)."""
    return antenna.model_copy(update={"pattern": "directional"})


def radio_map(scene: Any, rx_antenna: Antenna, settings: SionnaSettings,
              centre_m: tuple[float, float, float], n_cells: tuple[int, int], cell_m: float
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One Sionna radio map of a scene on a horizontal plane: path gains [ny, nx] for an
    isotropic receiver and [8, ny, nx] for `rx_antenna` (its directional element) at the 8
    headings, transmitter antenna included."""
    mi = importlib.import_module("mitsuba")
    solver = _heading_maps_class()(_directional(rx_antenna))
    nx, ny = n_cells
    rm = solver(scene, center=mi.Point3f(*(float(c) for c in centre_m)),
                orientation=mi.Point3f(0.0, 0.0, 0.0), size=mi.Point2f(nx * cell_m, ny * cell_m),
                cell_size=mi.Point2f(cell_m, cell_m), samples_per_tx=int(settings.rays),
                max_depth=int(settings.max_depth), los=True, specular_reflection=True,
                diffuse_reflection=False, refraction=True, diffraction=settings.diffraction,
                edge_diffraction=settings.diffraction, seed=int(settings.seed))
    iso = np.asarray(rm.path_gain.numpy(), dtype=float)[0]
    heads = np.stack([np.asarray(layer._pathgain_map.numpy(), dtype=float)[0]
                      for layer in solver.maps.layers])
    if iso.shape != (ny, nx):
        raise RuntimeError(f"Sionna map shape {iso.shape} is not the requested {(ny, nx)}")
    return iso, heads


def _plane_maps(mission: Mission, settings: SionnaSettings, pol: str, centre_xy: Any,
                n_cells: tuple[int, int], cell_m: float) -> tuple[Any, Any]:
    from rf_world.engines.sionna_scene import build_scene

    centre = (float(centre_xy[0]), float(centre_xy[1]), float(mission.uav.altitude_m))
    return radio_map(build_scene(mission, polarization=pol), mission.uav.receiver.antenna,
                     settings, centre, n_cells, cell_m)


def solve(mission: Mission, settings: SionnaSettings) -> SionnaResult:
    """Run Sionna RT for the mission's grid (both receivers at once). Needs the extra.

    'VH' runs a vertically and a horizontally polarised transmitter one after the other
    (cheaper than one dual-polarised array) and averages their maps.

    Near the victim the power varies strongly within a cell, so a cell's average is not the
    reading at its centre (the cell right above the victim reads some 2 dB low, 0.2 dB at
    2 m). The cells within `NEAR_M` of the victim therefore hold a second map's value: the
    power averaged over the middle fifth (per side) of the cell.
    """
    import sionna.rt  # noqa: F401 - selects Mitsuba's variant

    dr = importlib.import_module("drjit")
    spec = GridSpec.for_mission(mission)
    s = spec.spacing_m
    centre = (spec.origin_x + (spec.nx - 1) * s / 2, spec.origin_y + (spec.ny - 1) * s / 2)
    vx, vy = mission.victim_xy()
    cy, cx = spec.cell_of(vx, vy)
    k = int(math.ceil(NEAR_M / s))
    near_x = np.arange(max(cx - k, 0), min(cx + k, spec.nx - 1) + 1)
    near_y = np.arange(max(cy - k, 0), min(cy + k, spec.ny - 1) + 1)
    fine_centre = (spec.origin_x + (near_x[0] + near_x[-1]) * s / 2,
                   spec.origin_y + (near_y[0] + near_y[-1]) * s / 2)
    iso = np.zeros(spec.shape)
    heads = np.zeros((len(HEADINGS_DEG), *spec.shape))
    pols = ("V", "H") if settings.polarization == "VH" else ("V",)
    t0 = time.perf_counter()
    for pol in pols:
        i, h = _plane_maps(mission, settings, pol, centre, (spec.nx, spec.ny), s)
        fi, fh = _plane_maps(mission, settings, pol, fine_centre,
                             (len(near_x) * _SUB, len(near_y) * _SUB), s / _SUB)
        mid = slice(_SUB // 2, None, _SUB)  # the middle fine cell of every coarse cell
        xx, yy = np.meshgrid(near_x, near_y)
        d = np.hypot(spec.origin_x + xx * s - vx, spec.origin_y + yy * s - vy)
        near = d <= NEAR_M
        i[yy[near], xx[near]] = fi[mid, mid][near]
        h[:, yy[near], xx[near]] = fh[:, mid, mid][:, near]
        iso += i / len(pols)
        heads += h / len(pols)
    dr.sync_thread()
    rx_gain = 10.0 ** (float(mission.uav.receiver.antenna.gain_dbi) / 10.0)
    return SionnaResult(iso=iso * rx_gain, headings=heads, wall_s=time.perf_counter() - t0)


def _mission_key(mission: Mission) -> dict[str, Any]:
    """The parts of a mission a Sionna result depends on (not its training or search)."""
    d = mission.model_dump(mode="json", by_alias=True)
    rx = dict(d["uav"]["receiver"]["antenna"])
    rx.pop("pattern")  # both receivers are computed at once
    return {"floorplan": d["floorplan"], "victim": d["victim"],
            "altitude_m": d["uav"]["altitude_m"], "rx": rx,
            "grid": GridSpec.for_mission(mission).to_meta()}


def raw_cache_path(mission: Mission, settings: SionnaSettings, cache_dir: Path) -> Path:
    """Where the Sionna result of a mission and settings is cached."""
    blob = json.dumps({"mission": _mission_key(mission), "settings": settings.key()},
                      sort_keys=True)
    key = hashlib.sha256(blob.encode()).hexdigest()[:20]
    return cache_dir / f"{mission.name}-sionna-{key}.npz"


def result_for(mission: Mission, settings: SionnaSettings, cache_dir: Path | None
               ) -> SionnaResult:
    """The cached result, or a fresh one (written to the cache when there is one)."""
    path = raw_cache_path(mission, settings, cache_dir) if cache_dir is not None else None
    if path is not None and path.is_file():
        with contextlib.suppress(OSError, ValueError, KeyError), np.load(path) as z:
            return SionnaResult(iso=z["iso"], headings=z["headings"], wall_s=float(z["wall_s"]))
    result = solve(mission, settings)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
        with contextlib.suppress(OSError):
            with open(tmp, "xb") as fh:
                np.savez(fh, iso=result.iso, headings=result.headings,
                         wall_s=np.float64(result.wall_s))
            os.replace(tmp, path)
        tmp.unlink(missing_ok=True)
    return result


def grid_mean_dbm(mission: Mission, settings: SionnaSettings | None = None, *,
                  cache_dir: Path | None = None) -> NDArray[np.float64]:
    """The deterministic local mean (dBm) [ny * nx, H] on the mission's grid, row-major:
    8 headings for a directional receiver, 1 layer for omni."""
    res = result_for(mission, settings or SionnaSettings(), cache_dir)
    p = float(mission.victim.tx_power_dbm)
    directional = mission.uav.receiver.antenna.pattern == "directional"
    gain = res.headings if directional else res.iso[None]
    with np.errstate(divide="ignore"):
        rss = p + 10.0 * np.log10(gain)
    return np.asarray(rss.reshape(rss.shape[0], -1).T)
