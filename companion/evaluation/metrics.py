"""The figures of a search (docs/DESIGN.md section 9), per start and in summary.

SPL is Anderson et al. 2018, "On Evaluation of Embodied Navigation Agents": for one start,
S * l / max(p, l), with S in {0, 1} success, l the shortest path length and p the path flown;
averaged over starts. The path ratio p / l is averaged over successful starts only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["StartFigures", "Summary", "spl", "summarise"]


def spl(success: bool, shortest_m: float, path_m: float) -> float:
    """Success weighted by (normalised inverse) path length, for one start."""
    if not success or not math.isfinite(shortest_m):
        return 0.0
    longest = max(path_m, shortest_m)
    return 1.0 if longest <= 0 else shortest_m / longest


@dataclass(frozen=True)
class StartFigures:
    """One evaluated start: plan position (m), cell, and every figure of docs/DESIGN.md 9."""

    method: str
    start_xy: tuple[float, float]
    start_cell: tuple[int, int]
    success: bool
    outcome: str
    steps: int
    path_m: float
    shortest_m: float
    ratio: float | None
    spl: float
    optimum_m: float
    """shortest path under the flight's found rule (reading at the heading flown)"""
    wall_blocks: int
    wall_penetrations: int
    flight_time_s: float
    compute_s: float

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["start_xy"] = list(self.start_xy)
        d["start_cell"] = list(self.start_cell)
        return d


@dataclass(frozen=True)
class Summary:
    method: str
    n_starts: int
    success_rate: float
    mean_ratio: float | None
    max_ratio: float | None
    mean_ratio_to_optimum: float | None
    spl: float
    mean_steps: float
    mean_path_m: float
    wall_blocks: int
    wall_penetrations: int
    mean_flight_time_s: float
    compute_s: float

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def summarise(method: str, rows: list[StartFigures]) -> Summary:
    n = len(rows)
    ok = [r for r in rows if r.success]
    ratios = [r.ratio for r in ok if r.ratio is not None]
    to_opt = [r.path_m / r.optimum_m for r in ok if 0 < r.optimum_m < math.inf]
    return Summary(
        method=method, n_starts=n,
        success_rate=len(ok) / n if n else 0.0,
        mean_ratio=sum(ratios) / len(ratios) if ratios else None,
        max_ratio=max(ratios) if ratios else None,
        mean_ratio_to_optimum=sum(to_opt) / len(to_opt) if to_opt else None,
        spl=sum(r.spl for r in rows) / n if n else 0.0,
        mean_steps=sum(r.steps for r in rows) / n if n else 0.0,
        mean_path_m=sum(r.path_m for r in rows) / n if n else 0.0,
        wall_blocks=sum(r.wall_blocks for r in rows),
        wall_penetrations=sum(r.wall_penetrations for r in rows),
        mean_flight_time_s=sum(r.flight_time_s for r in rows) / n if n else 0.0,
        compute_s=sum(r.compute_s for r in rows),
    )
