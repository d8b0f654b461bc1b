"""Draw a building of a kind from a seed, check it, place the victim, write mission and PNG.

The seed alone fixes the building: the random generator is `numpy.random.default_rng((seed,
kind number))`, and everything written (YAML text, picture) follows from what it draws. A drawn
layout is kept only when every free cell of its search grid is reachable from the take-off
cell through the mission's move table (`rf_world.grid.SearchGrid`: 8-connected, no corner
cutting) and it has at most `MAX_FREE_CELLS` free cells; otherwise the same generator draws
again. The victim goes on a random free cell of a room, at least `VICTIM_MIN_PATH_M` of flight
from the start when the building has one, where some cell around it reaches the found
threshold (so the mission's RSS map has a found cell). With `victims=K` the first victim is
drawn exactly so, then K - 1 more from the same generator, each at least `VICTIMS_APART_M`
from the others and reaching the found threshold alone; K = 1 draws nothing more, so its file
is the one-victim file, byte for byte.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rf_world.errors import RfWorldError
from rf_world.generate.common import Building, mission_data, mission_yaml
from rf_world.generate.hospital import build as build_hospital
from rf_world.generate.layout import LayoutError
from rf_world.generate.office import build as build_office
from rf_world.generate.warehouse import build as build_warehouse
from rf_world.grid import HEADINGS_DEG, SearchGrid
from rf_world.mission import Mission, load_mission, parse_mission
from rf_world.radio.scene import RadioScene

__all__ = ["KINDS", "GenerateError", "Generated", "generate", "write_buildings"]

KINDS: dict[str, Callable[[np.random.Generator], Building]] = {
    "office": build_office,
    "hospital": build_hospital,
    "warehouse": build_warehouse,
}
_KIND_NUMBER = {"office": 1, "hospital": 2, "warehouse": 3}  # fixed: part of every seed
MAX_FREE_CELLS = 1500
VICTIM_MIN_PATH_M = 10.0
MAX_DRAWS = 200
VICTIM_TRIES = 5
VICTIMS_APART_M = 5.0


class GenerateError(RfWorldError, ValueError):
    """A bad request to the generator (kind, seed, count) or a layout that never closed."""


@dataclass(frozen=True)
class Generated:
    """One generated mission: its parsed form, the YAML text written, its search grid and
    how many layouts were drawn to get it."""

    mission: Mission
    text: str
    building: Building
    grid: SearchGrid  # of `mission` (the move table the check ran on)
    draws: int
    free_cells: int


def mission_name(kind: str, seed: int, victims: int = 1) -> str:
    """`<kind>-s<seed>`, with `-k<K>` for K > 1 victims."""
    return f"{kind}-s{seed}" + (f"-k{victims}" if victims > 1 else "")


def generate(kind: str, seed: int, victims: int = 1) -> Generated:
    """The building of `kind` for `seed` with `victims` phones (pure: the same arguments give
    the same text)."""
    if kind not in KINDS:
        raise GenerateError(f"unknown kind {kind!r} (choose from {', '.join(KINDS)})")
    if seed < 0:
        raise GenerateError(f"--seed must be >= 0 (got {seed})")
    if victims < 1:
        raise GenerateError(f"--victims must be >= 1 (got {victims})")
    rng = np.random.default_rng((seed, _KIND_NUMBER[kind]))
    name = mission_name(kind, seed, victims)
    problems: list[str] = []
    for draw in range(1, MAX_DRAWS + 1):
        try:
            building = KINDS[kind](rng)
        except LayoutError as exc:
            problems.append(str(exc))
            continue
        data = mission_data(building, name=name, victim=building.start_m, radio_seed=seed)
        mission = parse_mission(data, source=f"<{name}>")
        grid = SearchGrid(mission)
        free = grid.free
        n_free = int(free.sum())
        if n_free > MAX_FREE_CELLS:
            problems.append(f"{n_free} free cells")
            continue
        start = grid.spec.cell_of(*mission.uav.start)
        targets = np.zeros_like(free)
        targets[start] = True
        dist = grid.shortest_path_m(targets)
        if not np.isfinite(dist[free]).all():
            problems.append(f"{int((~np.isfinite(dist[free])).sum())} free cells unreachable")
            continue
        for _try in range(VICTIM_TRIES):
            victim = _victim_cell(rng, building, grid, dist)
            if victim is None:
                break
            data = mission_data(building, name=name, victim=victim, radio_seed=seed)
            mission = parse_mission(data, source=f"<{name}>")
            if _found_near_victim(mission, grid):
                break
            victim = None
        if victim is None:
            problems.append("no free cell for the victim reaches the found threshold")
            continue
        more = _more_victims(rng, building, grid, dist, victim, victims - 1, name, seed)
        if more is None:
            problems.append(f"no room for {victims} victims {VICTIMS_APART_M:g} m apart")
            continue
        if more:
            data = mission_data(building, name=name, victim=victim, radio_seed=seed,
                                more=more)
            mission = parse_mission(data, source=f"<{name}>")
        flags = f" --victims {victims}" if victims > 1 else ""
        header = [f"Generated by `rf-world generate {kind} --seed {seed}{flags}` "
                  "(rf_world.generate):",
                  building.summary + ".",
                  f"{n_free} free cells; every one is reachable from the start.",
                  "Regenerate it rather than edit it: the same seed gives the same file."]
        text = mission_yaml(data, header)
        return Generated(mission=mission, text=text,
                         building=building, grid=grid, draws=draw, free_cells=n_free)
    raise GenerateError(f"{kind} seed {seed}: no valid layout in {MAX_DRAWS} draws "
                        f"(last: {problems[-1] if problems else '?'})")


def _more_victims(rng: np.random.Generator, building: Building, grid: SearchGrid,
                  dist: np.ndarray, first: tuple[float, float], k: int, name: str,
                  seed: int) -> tuple[tuple[float, float], ...] | None:
    """`k` more victims, each `VICTIMS_APART_M` from the others and reaching the found
    threshold alone; None when the building has no room for them."""
    placed = [first]
    for _ in range(k):
        for _try in range(VICTIM_TRIES):
            xy = _victim_cell(rng, building, grid, dist, apart_from=tuple(placed))
            if xy is None:
                return None
            alone = parse_mission(mission_data(building, name=name, victim=xy,
                                               radio_seed=seed), source=f"<{name}>")
            if _found_near_victim(alone, grid):
                placed.append(xy)
                break
        else:
            return None
    return tuple(placed[1:])


def _victim_cell(rng: np.random.Generator, building: Building, grid: SearchGrid,
                 dist: np.ndarray, apart_from: tuple[tuple[float, float], ...] = ()
                 ) -> tuple[float, float] | None:
    """A random free cell of a victim region, far from the start when one is, and at least
    `VICTIMS_APART_M` from the victims `apart_from`."""
    labels = building.layout.labels  # [x, y]: square (i, j) is cell (iy=j, ix=i)
    spec = grid.spec
    iy, ix = np.nonzero(grid.free)
    sq_i = np.floor(spec.x_m[ix]).astype(int)
    sq_j = np.floor(spec.y_m[iy]).astype(int)
    in_room = np.isin(labels[sq_i, sq_j], sorted(building.victim_regions))
    for vx, vy in apart_from:
        in_room &= np.hypot(spec.x_m[ix] - vx, spec.y_m[iy] - vy) >= VICTIMS_APART_M
    for far in (VICTIM_MIN_PATH_M, 0.0):
        ok = np.flatnonzero(in_room & (dist[iy, ix] >= far))
        if len(ok):
            k = int(ok[int(rng.integers(len(ok)))])
            return spec.center(int(iy[k]), int(ix[k]))
    return None


def _found_near_victim(mission: Mission, grid: SearchGrid) -> bool:
    """Does some free cell near the victim reach the found threshold (the full radio model
    at the drone's altitude, best heading)? Then the mission's map has a found cell."""
    scene = RadioScene(mission, geometry=grid.geometry)
    c = grid.spec.centers()
    vx, vy = mission.victim_xy()
    near = grid.free & (np.hypot(c[..., 0] - vx, c[..., 1] - vy)
                        <= mission.search.found_radius_m + 0.5)
    pts = c[near]
    if not len(pts):
        return False
    heads = HEADINGS_DEG if scene.rx_antenna.directional else np.zeros(1)
    rss = scene.local_mean_dbm(np.column_stack([pts, np.full(len(pts), mission.uav.altitude_m)]),
                               heads[None, :])
    return bool(rss.max() >= scene.threshold_dbm)


def write_buildings(kind: str, seed: int, count: int, out_dir: str | os.PathLike[str], *,
                    pictures: bool = True, victims: int = 1) -> list[Path]:
    """Write buildings of `kind` for seeds `seed` .. `seed + count - 1` into `out_dir`:
    `<kind>-s<seed>.yaml` and its plan `<kind>-s<seed>.png` (`-k<K>` before the suffix with
    K > 1 `victims`). Returns the files written."""
    if victims < 1:
        raise GenerateError(f"--victims must be >= 1 (got {victims})")
    if kind not in KINDS:
        raise GenerateError(f"unknown kind {kind!r} (choose from {', '.join(KINDS)})")
    if count < 1:
        raise GenerateError(f"--count must be >= 1 (got {count})")
    if seed < 0:
        raise GenerateError(f"--seed must be >= 0 (got {seed})")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise GenerateError(f"--out {out}: not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied", str(out))
    except OSError as exc:
        raise GenerateError(f"--out {out}: cannot write there ({exc.strerror or exc})") from exc
    written = []
    for s in range(seed, seed + count):
        g = generate(kind, s, victims)
        path = out / f"{g.mission.name}.yaml"
        try:
            path.write_text(g.text, encoding="utf-8")
        except OSError as exc:
            raise GenerateError(f"--out {out}: cannot write {path.name} "
                                f"({exc.strerror or exc})") from exc
        load_mission(path)  # what was written is what was checked
        written.append(path)
        if pictures:
            from rf_world.generate.picture import plot_plan

            written.append(plot_plan(g.mission, out / f"{g.mission.name}.png"))
    return written
