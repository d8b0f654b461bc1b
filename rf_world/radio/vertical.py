"""Floor and ceiling bounces, separated from the plan view.

Walls are vertical and span floor (z = 0) to ceiling (z = H), so the floor and ceiling only
fold a path vertically: mirroring the transmitter in them changes its height, never its plan
position, and mirroring in a wall never changes a height. A 3-D path is therefore a plan-view
path (length L2, `rf_world.radio.beams`) with a vertical pattern: no bounce, or v bounces
alternating floor and ceiling, starting with either. Its unfolded length is
sqrt(L2^2 + Z^2), Z = |z_rx - z_image|, with z_image the transmitter height mirrored in the
bounce planes in order. Every 3-D path of the image method appears exactly once this way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["VerticalPatterns", "fold_points"]


@dataclass(frozen=True)
class VerticalPatterns:
    """The vertical bounce patterns of up to `max_bounces` bounces, as parallel arrays.

    `planes[p]`: the bounce planes in path order (0 floor, 1 ceiling); `z_img[p]` the mirrored
    transmitter height (m); `bounces[p]`; `first_sign[p]`: -1 when the path leaves the
    transmitter downward (first bounce on the floor), +1 upward, 0 without bounces.
    """

    planes: tuple[tuple[int, ...], ...]
    z_img: NDArray[np.float64]
    bounces: NDArray[np.int64]
    first_sign: NDArray[np.float64]

    @classmethod
    def build(cls, tx_z: float, height_m: float, max_bounces: int, *, floor: bool,
              ceiling: bool) -> VerticalPatterns:
        seqs: list[tuple[int, ...]] = [()]
        starts = [s for s, on in ((0, floor), (1, ceiling)) if on]
        for v in range(1, max_bounces + 1):
            for s in starts:
                seq = tuple((s + i) % 2 for i in range(v))
                if all((floor if b == 0 else ceiling) for b in seq):
                    seqs.append(seq)
        z = []
        for seq in seqs:
            zz = float(tx_z)
            for b in seq:
                zz = -zz if b == 0 else 2.0 * height_m - zz
            z.append(zz)
        return cls(planes=tuple(seqs), z_img=np.asarray(z, dtype=float),
                   bounces=np.asarray([len(s) for s in seqs], dtype=np.int64),
                   first_sign=np.asarray([0.0 if not s else (-1.0 if s[0] == 0 else 1.0)
                                          for s in seqs]))


def fold_points(z_img: float, z_rx: float, height_m: float, planes: tuple[int, ...],
                l2: float) -> list[tuple[float, int]]:
    """Where along the plan-view path (distance from the transmitter, m) each bounce of a
    pattern happens, in path order: (distance, plane) with plane 0 floor, 1 ceiling.

    The unfolded height runs linearly from `z_img` (at 0) to `z_rx` (at `l2`); a bounce is where
    it crosses a level m * H (floor for even m, ceiling for odd m).
    """
    out: list[tuple[float, int]] = []
    if not planes:
        return out
    lo, hi = sorted((z_img, z_rx))
    levels = [m for m in range(int(np.floor(lo / height_m)) - 1, int(np.ceil(hi / height_m)) + 2)
              if lo < m * height_m < hi]
    for m in levels:
        frac = (m * height_m - z_img) / (z_rx - z_img)
        out.append((frac * l2, 0 if m % 2 == 0 else 1))
    out.sort()
    return out


def fold_z(z_unfolded: float, height_m: float) -> float:
    """The real height (m) of an unfolded height: mirrored back into [0, H]."""
    period = 2.0 * height_m
    z = z_unfolded % period
    return float(z if z <= height_m else period - z)
