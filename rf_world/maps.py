"""RSS maps on the search grid: compute, save/load (.npz), cache by mission hash, heat maps.

A map holds what the training environment sees: for every cell centre at the drone's altitude
and every heading (8 in action order for a directional receiver, 1 for omni) the local-mean
RSS: the deterministic model plus the mission's shadowing field. No per-sample fading. Below
the receiver's sensitivity (`uav.receiver.sensitivity_dbm`) it reports no signal: NaN.

File format (docs/DESIGN.md section 4.7): `rss_dbm` float32 [n_headings, ny, nx], `x_m` [nx],
`y_m` [ny], `free` bool [ny, nx], `found` bool [ny, nx], `threshold_dbm` float64 scalar and
`meta` (a JSON string: format, mission name and sha256, grid, model settings).
"""

from __future__ import annotations

import contextlib
import json
import os
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from rf_world.compiled import CompiledMission, compile_mission
from rf_world.engines import settings_meta
from rf_world.errors import MapError
from rf_world.grid import ACTION_NAMES, HEADINGS_DEG
from rf_world.mission import Mission
from rf_world.radio.scene import MODEL_VERSION, RadioScene

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["MAP_FORMAT", "RssMap", "compute_map", "default_cache_dir", "draw_plan", "load_map",
           "map_for", "place_legend", "plot_heatmap", "save_map"]

MAP_FORMAT = "rf-world-map/1"
_KEYS = ("rss_dbm", "x_m", "y_m", "free", "found", "threshold_dbm", "meta")


@dataclass(frozen=True)
class RssMap:
    """An RSS map on a mission's grid (see the module docstring for shapes and units)."""

    rss_dbm: NDArray[np.float32]
    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    free: NDArray[np.bool_]
    found: NDArray[np.bool_]
    threshold_dbm: float
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_headings(self) -> int:
        return int(self.rss_dbm.shape[0])

    @property
    def headings_deg(self) -> NDArray[np.float64]:
        """Receiver heading (deg) of each layer of `rss_dbm`; [0] for an omni receiver."""
        return HEADINGS_DEG.copy() if self.n_headings == 8 else np.zeros(1)

    def best_dbm(self) -> NDArray[np.float32]:
        """[ny, nx] the RSS at the best heading of each cell; NaN where no heading has signal."""
        return np.asarray(np.fmax.reduce(self.rss_dbm, axis=0))


def compute_map(source: Mission | CompiledMission, *, progress: bool = False,
                scene: RadioScene | None = None, parallel: bool = False,
                engine: str = "fast", engine_settings: Any = None,
                cache_dir: str | os.PathLike[str] | None = None) -> RssMap:
    """The mission's RSS map: every cell centre at `uav.altitude_m`, every heading.

    `found` marks free cells whose best-heading RSS reaches the found threshold.
    `progress` shows a tqdm bar (on stderr) over row blocks. `parallel` uses numba threads
    (not in processes that fork workers afterwards; see `rf_world.radio.Propagator`).
    `engine` fills the deterministic part: "fast" (`rf_world.radio`) or "sionna" (Sionna RT,
    `engine_settings` a `SionnaSettings`, its raw result cached in `cache_dir`); the
    shadowing field is ours either way.
    """
    world = source if isinstance(source, CompiledMission) else compile_mission(source)
    mission = world.mission
    scene = scene or world.scene(parallel=parallel)
    grid = world.grid
    spec = grid.spec
    centres = spec.centers().reshape(-1, 2)
    points = np.column_stack([centres, np.full(len(centres), mission.uav.altitude_m)])
    directional = scene.rx_antenna.directional
    headings = HEADINGS_DEG if directional else np.zeros(1)
    head = headings[None, :]
    n_blocks = 16 if progress else 1
    blocks = np.array_split(np.arange(len(points)), n_blocks)
    parts = []
    if progress:
        from tqdm import tqdm

        blocks = tqdm(blocks, desc=f"map {mission.name}", unit="block", leave=False)
    if engine == "fast":
        for idx in blocks:
            parts.append(scene.local_mean_dbm(points[idx], head))
        rss = np.concatenate(parts, axis=0)  # [ny*nx, H]
    else:
        from rf_world.engines import engine_mean_dbm

        rss = (engine_mean_dbm(engine, mission, engine_settings, cache_dir)
               + scene.shadowing_db(points)[:, None])
    rss_map = rss.T.reshape(len(headings), spec.ny, spec.nx).astype(np.float32)
    rss_map[rss_map < mission.uav.receiver.sensitivity_dbm] = np.nan  # no signal
    free = grid.free.copy()
    with np.errstate(invalid="ignore"):
        found = (np.fmax.reduce(rss_map, axis=0) >= scene.threshold_dbm) & free
    meta = {
        "format": MAP_FORMAT,
        "mission": mission.name,
        "mission_sha256": mission.sha256,
        "grid": spec.to_meta(),
        "altitude_m": mission.uav.altitude_m,
        "headings_deg": headings.tolist(),
        "heading_names": list(ACTION_NAMES) if directional else ["omni"],
        **scene.settings(),
        **settings_meta(engine, engine_settings),
    }
    return RssMap(rss_dbm=rss_map, x_m=spec.x_m.copy(), y_m=spec.y_m.copy(), free=free,
                  found=found, threshold_dbm=float(scene.threshold_dbm), meta=meta)


def save_map(m: RssMap, path: str | os.PathLike[str]) -> Path:
    """Write a map as .npz (atomically: a temporary file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # A unique sibling, created with the umask's permissions (mkstemp would make it 0600).
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        with open(tmp, "xb") as fh:
            np.savez_compressed(fh, rss_dbm=m.rss_dbm.astype(np.float32), x_m=m.x_m, y_m=m.y_m,
                                free=m.free.astype(bool), found=m.found.astype(bool),
                                threshold_dbm=np.float64(m.threshold_dbm),
                                meta=np.array(json.dumps(m.meta, sort_keys=True)))
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load_map(path: str | os.PathLike[str]) -> RssMap:
    """Read a map written by `save_map`; `MapError` if it is missing, damaged or malformed."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in _KEYS if k not in z.files]
            if missing:
                raise MapError(f"{path}: not an RSS map (missing {', '.join(missing)})")
            arrays = {k: z[k] for k in _KEYS}
    except MapError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise MapError(f"{path}: cannot read RSS map: {exc}") from exc
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError as exc:
        raise MapError(f"{path}: meta is not JSON: {exc}") from exc
    rss = arrays["rss_dbm"]
    x_m, y_m = arrays["x_m"], arrays["y_m"]
    free, found = arrays["free"], arrays["found"]
    if not isinstance(meta, dict) or meta.get("format") != MAP_FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else meta
        raise MapError(f"{path}: unknown map format {got!r} (expected {MAP_FORMAT})")
    shape = (y_m.shape[0], x_m.shape[0])
    if (rss.ndim != 3 or rss.shape[0] not in (1, 8) or rss.shape[1:] != shape
            or free.shape != shape or found.shape != shape or rss.dtype != np.float32
            or free.dtype != bool or found.dtype != bool):
        raise MapError(f"{path}: inconsistent array shapes or types "
                       f"(rss_dbm {rss.shape} {rss.dtype}, grid {shape})")
    return RssMap(rss_dbm=rss, x_m=x_m.astype(float), y_m=y_m.astype(float), free=free,
                  found=found, threshold_dbm=float(arrays["threshold_dbm"]), meta=meta)


def default_cache_dir() -> Path:
    """$SAR_CACHE_DIR, else ~/.cache/uav-rf-sar/maps."""
    env = os.environ.get("SAR_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "uav-rf-sar" / "maps"


def cache_path(mission: Mission | CompiledMission,
               cache_dir: str | os.PathLike[str] | None = None, *,
               engine: str = "fast", engine_settings: Any = None) -> Path:
    """Where `map_for` keeps a mission's map: keyed by mission sha256 and model version, and
    for another engine than "fast" by the engine and its settings too."""
    if isinstance(mission, CompiledMission):
        mission = mission.mission
    base = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    extra = "" if engine == "fast" else \
        f"-{engine}-{settings_meta(engine, engine_settings)['engine_key']}"
    return base / f"{mission.name}-{mission.sha256[:20]}-{MODEL_VERSION}{extra}.npz"


def map_for(source: Mission | CompiledMission,
            cache_dir: str | os.PathLike[str] | None = None, *,
            progress: bool = False, engine: str = "fast",
            engine_settings: Any = None) -> RssMap:
    """The mission's map, from the cache when a matching one is there, else computed (from the
    compiled mission, compiled here from a parsed one) and cached.

    A damaged or mismatching cache file is recomputed and replaced.
    """
    mission = source.mission if isinstance(source, CompiledMission) else source
    path = cache_path(mission, cache_dir, engine=engine, engine_settings=engine_settings)
    want = settings_meta(engine, engine_settings)
    if path.exists():
        try:
            cached = load_map(path)
        except MapError:
            cached = None
        if (cached is not None and cached.meta.get("mission_sha256") == mission.sha256
                and cached.meta.get("model_version") == MODEL_VERSION
                and cached.meta.get("engine", "fast") == engine
                and cached.meta.get("engine_key") == want.get("engine_key")):
            return cached
    m = compute_map(source, progress=progress, engine=engine, engine_settings=engine_settings,
                    cache_dir=path.parent)
    # An unwritable cache only costs the next caller a recomputation.
    with contextlib.suppress(OSError):
        save_map(m, path)
    return m


# ---- pictures ---------------------------------------------------------------------------

def draw_plan(ax: Axes, mission: Mission, *, victim: bool = True, start: bool = True,
              legend: bool = True) -> None:
    """Draw walls (to scale), doors, windows, the victim and the start on plan-frame axes."""
    from rf_world.geometry import FloorPlanGeometry

    geo = FloorPlanGeometry(mission.floorplan)
    w, h = mission.floorplan.size_m
    # Lines of a fixed visual width: at map scale a 0.2 m wall would be a pixel thin.
    for p in geo.pieces:
        xs, ys = (p.a[0], p.b[0]), (p.a[1], p.b[1])
        if p.kind == 2:
            ax.plot(xs, ys, color="#ff8c00", linewidth=3.2, solid_capstyle="butt", zorder=5)
        else:
            ax.plot(xs, ys, color="black", linewidth=1.2 + 6.0 * p.thickness_m,
                    solid_capstyle="projecting", zorder=4)
    for op in mission.floorplan.openings:
        if op.kind != "door":
            continue
        i = geo.host_wall(op)
        if i is None:
            continue
        u = _host_direction(mission, i)
        c = np.asarray(op.center, float)
        lo, hi = c - u * op.width_m / 2, c + u * op.width_m / 2
        ax.plot([lo[0], hi[0]], [lo[1], hi[1]], color="#ff00ff", linewidth=3.2,
                solid_capstyle="butt", zorder=5)
    ax.plot([], [], color="#ff00ff", linewidth=3, label="door")
    ax.plot([], [], color="#ff8c00", linewidth=3, label="window")
    if victim and mission.victim.position is not None:
        vx, vy = mission.victim_xy()
        ax.plot(vx, vy, marker="*", markersize=14, color="red", markeredgecolor="white",
                linestyle="none", zorder=6, label="victim")
        ant = mission.victim.antenna
        if ant.pattern == "directional":
            az = np.radians(ant.boresight_deg or 0.0)
            ax.annotate("", xy=(vx + 3 * np.sin(az), vy + 3 * np.cos(az)), xytext=(vx, vy),
                        arrowprops={"arrowstyle": "->", "color": "red", "lw": 1.5}, zorder=6)
    if start:
        sx, sy = mission.uav.start
        ax.plot(sx, sy, marker="^", markersize=10, color="white", markeredgecolor="black",
                linestyle="none", zorder=6, label="start")
    ax.set_xlim(-1, w + 1)
    ax.set_ylim(-1, h + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    if legend:
        place_legend(ax)


def place_legend(ax: Axes) -> None:
    """The plan's legend in one row under the x label (for figures saved with a tight box).

    Call it after everything that resizes the axes (colour bars) has been added.
    """
    fig = ax.figure
    ax.apply_aspect()
    pos = ax.get_position()
    height_in = float(fig.get_size_inches()[1]) if hasattr(fig, "get_size_inches") else 6.0
    below = 34.0 / (height_in * 72.0)  # 34 pt: tick labels and the x label
    fig.legend(*ax.get_legend_handles_labels(), loc="upper center",
               bbox_to_anchor=(pos.x0 + pos.width / 2, pos.y0 - below), ncol=5, fontsize=7,
               frameon=False, handlelength=1.5, columnspacing=1.0)


def _host_direction(mission: Mission, host: int) -> NDArray[np.float64]:
    """Unit vector along host wall `host` (outer walls S, E, N, W first, then `walls`)."""
    if host < 4:
        return np.array([1.0, 0.0]) if host % 2 == 0 else np.array([0.0, 1.0])
    wall = mission.floorplan.walls[host - 4]
    d = np.asarray(wall.end, float) - np.asarray(wall.start, float)
    return np.asarray(d / np.linalg.norm(d))


def plot_heatmap(mission: Mission, rss_map: RssMap, path: str | os.PathLike[str],
                 heading: None | Literal["best"] | int = None, *, title: str | None = None,
                 vmin: float | None = None, vmax: float | None = None) -> Path:
    """A PNG heat map of the RSS with the plan drawn on top and the found region outlined.

    `heading`: None (the only layer, or the best heading), 'best', or a layer index 0..7.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if heading is None or heading == "best":
        data = rss_map.best_dbm()
        which = "best heading" if rss_map.n_headings > 1 else "omni"
    else:
        data = rss_map.rss_dbm[int(heading)]
        which = f"heading {ACTION_NAMES[int(heading)]}"
    shown = np.where(rss_map.free, data, np.nan)
    no_signal = rss_map.free & np.isnan(data)
    s = float(rss_map.x_m[1] - rss_map.x_m[0]) if rss_map.x_m.size > 1 else 1.0
    extent = (rss_map.x_m[0] - s / 2, rss_map.x_m[-1] + s / 2,
              rss_map.y_m[0] - s / 2, rss_map.y_m[-1] + s / 2)
    w, h = mission.floorplan.size_m
    fig, ax = plt.subplots(figsize=(2.0 + 6.5 * w / max(w, h), 1.0 + 6.5 * h / max(w, h)),
                           dpi=110)
    signal = bool(np.isfinite(shown).any())
    vmax = vmax if vmax is not None else (float(np.nanmax(shown)) if signal else 0.0)
    vmin = vmin if vmin is not None else (max(float(np.nanmin(shown)), vmax - 80.0) if signal
                                          else vmax - 80.0)
    ax.set_facecolor("#d9d9d9")  # cells the drone cannot occupy
    img = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", vmin=vmin, vmax=vmax,
                    interpolation="nearest", zorder=1)
    if no_signal.any():  # free cells below the receiver's sensitivity
        from matplotlib.colors import ListedColormap

        ax.imshow(np.where(no_signal, 1.0, np.nan), origin="lower", extent=extent,
                  cmap=ListedColormap(["white"]), vmin=0.0, vmax=1.0, interpolation="nearest",
                  zorder=1)
        ax.plot([], [], marker="s", markerfacecolor="white", markeredgecolor="#999999",
                linestyle="none", label="no signal")
    if rss_map.found.any():
        fy, fx = np.nonzero(rss_map.found)
        for ix, iy in zip(fx, fy, strict=True):  # outline every found cell
            ax.add_patch(Rectangle((rss_map.x_m[ix] - s / 2, rss_map.y_m[iy] - s / 2), s, s,
                                   fill=False, edgecolor="red", linewidth=1.0, zorder=3))
        ax.plot([], [], marker="s", markerfacecolor="none", markeredgecolor="red",
                linestyle="none", label="found")
    draw_plan(ax, mission, legend=False)
    fig.colorbar(img, ax=ax, label="RSS (dBm)", shrink=0.8)
    place_legend(ax)
    meta = rss_map.meta
    f_ghz = float(meta.get("frequency_hz", mission.victim.frequency_hz)) / 1e9
    n_found = int(rss_map.found.sum())
    ax.set_title(title or (f"{mission.name}: {f_ghz:g} GHz, RX {meta.get('rx_antenna', '?')} "
                           f"({which})\nfound >= {rss_map.threshold_dbm:.1f} dBm: "
                           f"{n_found} cell{'s' if n_found != 1 else ''}"), fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
