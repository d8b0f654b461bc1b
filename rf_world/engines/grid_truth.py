"""The emulated receiver's truth from a precomputed grid (an engine that only fills maps).

Sionna RT gives the deterministic local mean on the grid's cells, not at any point. At an
exact pose the truth is interpolated from that grid: bilinear over the four nearest cell
centres (clamped at the grid's edge) and, for a directional receiver, linearly between the two
nearest of the 8 heading layers (circularly), all in linear power (mW). The mission's
shadowing field, fading and receiver noise come on top, exactly as for the fast engine
(`rf_world.radio.sample_rss_dbm`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.radio.scene import RadioScene
from rf_world.radio.stochastic import sample_rss_dbm

__all__ = ["GridTruth", "interpolate_dbm"]


def interpolate_dbm(layers_dbm: NDArray[np.float64], x_m: NDArray[np.float64],
                    y_m: NDArray[np.float64], points_xy: ArrayLike,
                    headings_deg: ArrayLike) -> NDArray[np.float64]:
    """Local mean (dBm) [N] at plan points [N, 2] and receiver headings [N] (degrees).

    `layers_dbm` [H, ny, nx] on cell centres `x_m` [nx], `y_m` [ny] (uniform spacing); H = 1
    (omni: headings ignored) or H headings 360 / H apart starting at north.
    """
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    h = np.broadcast_to(np.asarray(headings_deg, dtype=float), (len(p),))
    with np.errstate(over="ignore"):
        lin = 10.0 ** (np.asarray(layers_dbm, dtype=float) / 10.0)
    n_h, ny, nx = lin.shape

    def axis(v: NDArray[np.float64], c: NDArray[np.float64]) -> tuple[Any, Any, Any]:
        if len(c) == 1:
            zero = np.zeros(len(v), dtype=int)
            return zero, zero, np.zeros(len(v))
        f = np.clip((v - c[0]) / (c[1] - c[0]), 0.0, len(c) - 1.0)
        i0 = np.minimum(np.floor(f).astype(int), len(c) - 2)
        return i0, i0 + 1, f - i0

    x0, x1, fx = axis(p[:, 0], np.asarray(x_m, dtype=float))
    y0, y1, fy = axis(p[:, 1], np.asarray(y_m, dtype=float))
    if n_h == 1:
        h0 = h1 = np.zeros(len(p), dtype=int)
        fh = np.zeros(len(p))
    else:
        step = 360.0 / n_h
        fh_all = (h % 360.0) / step
        h0 = np.floor(fh_all).astype(int) % n_h
        h1 = (h0 + 1) % n_h
        fh = fh_all - np.floor(fh_all)

    def plane(layer: NDArray[np.int64]) -> NDArray[np.float64]:
        return np.asarray(
            lin[layer, y0, x0] * (1 - fx) * (1 - fy) + lin[layer, y0, x1] * fx * (1 - fy)
            + lin[layer, y1, x0] * (1 - fx) * fy + lin[layer, y1, x1] * fx * fy)

    out = plane(h0) * (1 - fh) + plane(h1) * fh
    with np.errstate(divide="ignore"):
        return np.asarray(10.0 * np.log10(out))


@dataclass
class GridTruth:
    """`RadioScene.rss_dbm`'s contract, with the deterministic part read from a grid."""

    scene: RadioScene
    layers_dbm: NDArray[np.float64]  # [H, ny, nx]
    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]

    @classmethod
    def for_engine(cls, scene: RadioScene, engine: str, settings: Any = None,
                   cache_dir: Any = None) -> GridTruth:
        """The engine's grid for the scene's mission (computed, or from the cache)."""
        from rf_world.engines import engine_mean_dbm
        from rf_world.grid import GridSpec

        spec = GridSpec.for_mission(scene.mission)
        flat = engine_mean_dbm(engine, scene.mission, settings, cache_dir)  # [ny * nx, H]
        layers = np.asarray(flat).T.reshape(-1, spec.ny, spec.nx)
        return cls(scene=scene, layers_dbm=layers, x_m=spec.x_m, y_m=spec.y_m)

    def rss_dbm(self, points_xyz: ArrayLike, headings_deg: ArrayLike, *,
                rng: np.random.Generator | None = None,
                include_random: bool = True) -> NDArray[np.float64]:
        """RSS (dBm) [N] at points [N, 3] and headings [N] or scalar (deg)."""
        pts = np.asarray(points_xyz, dtype=float).reshape(-1, 3)
        mean = interpolate_dbm(self.layers_dbm, self.x_m, self.y_m, pts[:, :2], headings_deg)
        if rng is None or not include_random:
            return mean
        radio = self.scene.mission.radio
        local = mean + self.scene.shadowing_db(pts)
        return np.asarray(sample_rss_dbm(local[:, None], rng, fading=radio.fading,
                                         rician_k_db=radio.rician_k_db,
                                         noise_db=radio.noise_db)[:, 0])
