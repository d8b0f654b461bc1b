"""The random part of the channel: shadowing, fading and receiver noise, from a passed rng.

Shadowing is a property of the building, not of the sample: one spatially correlated
log-normal field per mission (seeded once), the same wherever and whenever it is evaluated.
Its autocorrelation is exponential, rho(d) = exp(-d / corr_m) (Gudmundson's model; corr_m is
the distance at which the correlation falls to 1/e). The field is drawn exactly on a fine
periodic grid by circulant embedding (the FFT of the covariance gives the spectrum), padded by
several correlation lengths so that the wrap-around does not correlate opposite sides of the
plan, and interpolated bilinearly in between nodes.

Fading is drawn afresh per sample: Rician with factor K (mean power 1) or Rayleigh
(exponential power, mean 1). Receiver noise is Gaussian in dB.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ShadowingField", "fading_power_gain", "sample_rss_dbm"]

FadingKind = Literal["none", "rician", "rayleigh"]


class ShadowingField:
    """A zero-mean Gaussian field (dB) with std `sigma_db` and exponential correlation.

    Covers the rectangle [0, size_x] x [0, size_y] (plus a metre of margin); points outside
    are clamped to the border. Nodes lie on multiples of `spacing_m`, so whole-metre cell
    centres are sampled exactly (no interpolation smoothing there).
    """

    def __init__(self, size_m: tuple[float, float], sigma_db: float, corr_m: float,
                 rng: np.random.Generator, *, spacing_m: float | None = None,
                 max_nodes: int = 1 << 22) -> None:
        if sigma_db < 0 or corr_m <= 0:
            raise ValueError("sigma_db must be >= 0 and corr_m > 0")
        self.sigma_db = float(sigma_db)
        self.corr_m = float(corr_m)
        h = spacing_m if spacing_m is not None else min(0.25, corr_m / 16.0)
        margin = 1.0
        pad = 4.0 * corr_m
        w, ht = float(size_m[0]), float(size_m[1])
        while True:
            nx_field = int(math.ceil((w + 2 * margin) / h)) + 1
            ny_field = int(math.ceil((ht + 2 * margin) / h)) + 1
            nx_fft = nx_field + int(math.ceil(2 * pad / h))
            ny_fft = ny_field + int(math.ceil(2 * pad / h))
            if nx_fft * ny_fft <= max_nodes or spacing_m is not None:
                break
            h *= 1.5
        self.spacing_m = h
        self.x0 = -math.ceil(margin / h) * h
        self.y0 = -math.ceil(margin / h) * h
        # Periodic distances on the FFT torus.
        ix = np.arange(nx_fft)
        iy = np.arange(ny_fft)
        dx = np.minimum(ix, nx_fft - ix) * h
        dy = np.minimum(iy, ny_fft - iy) * h
        dist = np.hypot(dy[:, None], dx[None, :])
        cov = np.exp(-dist / corr_m)
        spectrum = np.clip(np.fft.rfft2(cov).real, 0.0, None)
        white = rng.standard_normal((ny_fft, nx_fft))
        field = np.fft.irfft2(np.sqrt(spectrum) * np.fft.rfft2(white), s=(ny_fft, nx_fft))
        self.values_db = np.ascontiguousarray(field[:ny_field, :nx_field] * self.sigma_db)

    def __call__(self, points_xy: ArrayLike) -> NDArray[np.float64]:
        """Shadowing (dB) at plan points [N, >=2] (z ignored), bilinear between nodes."""
        p = np.asarray(points_xy, dtype=float).reshape(-1, np.shape(points_xy)[-1])
        v = self.values_db
        ny, nx = v.shape
        fx = np.clip((p[:, 0] - self.x0) / self.spacing_m, 0.0, nx - 1.0)
        fy = np.clip((p[:, 1] - self.y0) / self.spacing_m, 0.0, ny - 1.0)
        i0 = np.minimum(np.floor(fx).astype(np.int64), nx - 2)
        j0 = np.minimum(np.floor(fy).astype(np.int64), ny - 2)
        tx = fx - i0
        ty = fy - j0
        return np.asarray((v[j0, i0] * (1 - tx) + v[j0, i0 + 1] * tx) * (1 - ty)
                          + (v[j0 + 1, i0] * (1 - tx) + v[j0 + 1, i0 + 1] * tx) * ty)


def fading_power_gain(kind: FadingKind, shape: tuple[int, ...] | int, rng: np.random.Generator,
                      *, rician_k_db: float = 6.0) -> NDArray[np.float64]:
    """Small-scale fading power gains (linear, mean 1) of the given shape."""
    if kind == "none":
        return np.ones(shape)
    if kind == "rayleigh":
        return rng.exponential(1.0, size=shape)
    if kind == "rician":
        k = 10.0 ** (rician_k_db / 10.0)
        los = math.sqrt(k / (k + 1.0))
        s = math.sqrt(1.0 / (2.0 * (k + 1.0)))
        re = los + s * rng.standard_normal(shape)
        im = s * rng.standard_normal(shape)
        return np.asarray(re * re + im * im)
    raise ValueError(f"fading must be none, rician or rayleigh, got {kind!r}")


def sample_rss_dbm(mean_dbm: ArrayLike, rng: np.random.Generator, *, fading: FadingKind = "none",
                   rician_k_db: float = 6.0, noise_db: float = 0.0) -> NDArray[np.float64]:
    """One measurement per entry: local mean (dBm) faded and with Gaussian noise (std dB)."""
    m = np.asarray(mean_dbm, dtype=float)
    out = m.copy()
    if fading != "none":
        out = out + 10.0 * np.log10(fading_power_gain(fading, m.shape, rng,
                                                      rician_k_db=rician_k_db))
    if noise_db > 0:
        out = out + rng.normal(0.0, noise_db, size=m.shape)
    return out
