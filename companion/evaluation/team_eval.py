"""`companion eval MISSION --victims random:N --per-search K --uavs U`: a team in simulation.

Every belief method flies twice: as a team sharing one posterior per phone (named after the
method) and as U drones that do not share (`<method>_alone`), each searching by itself, the
team's find of a phone being the first declaration of it (`companion.evaluation.team`). The
worlds and seeds are `several_eval`'s: search s's truth from (world_seed, s, j), drone u's
frames from (world_seed, s, 1, u), the searchers' generator from (seed, s). A search that does
not find every victim counts its whole budget (K x `search.max_steps` rounds of one step) in
`time_to_all_s`'s median.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.evaluation.several import PhonesWorld, tour_of
from companion.evaluation.team import TeamRun, run_team_search, summarise_team, team_worlds
from companion.evaluation.truth import WorldDraw
from companion.search.plan import KnownPlan

__all__ = ["TeamEvaluation", "evaluate_team", "format_team_summary"]


@dataclass(frozen=True, eq=False)
class TeamEvaluation:
    """Every method's team searches."""

    mission: Any
    plan: KnownPlan
    victim_sets: list[list[tuple[float, float]]]
    uavs: int
    methods: tuple[str, ...]
    runs: dict[str, list[TeamRun]]
    draw: WorldDraw
    seed: int
    world_seed: int
    budget_s: float
    bounds: list[tuple[float, float]]
    """per search: the shortest tour through every victim's found disc (one drone's least
    path) and the farthest victim's shortest path (a team's least time with a drone per
    victim), metres"""

    def speedup_bound(self) -> float | None:
        """Median over searches of tour / farthest: the speedup of a team of U >= K drones that
        knows where the victims are (a drone straight to each) over one drone that knows (the
        shortest tour): the geometry's part of any team's speedup."""
        r = [t / f for t, f in self.bounds if f > 0 and np.isfinite(t) and np.isfinite(f)]
        return float(np.median(r)) if r else None

    def summaries(self) -> dict[str, dict[str, Any]]:
        return {m: summarise_team(self.runs[m], budget_s=self.budget_s) for m in self.methods}

    def to_json(self, with_paths: bool = False) -> dict[str, Any]:
        s = self.summaries()
        main = self.methods[0]
        return {
            "mission": {"name": self.mission.name, "sha256": self.mission.sha256},
            "uavs": self.uavs, "per_search": len(self.victim_sets[0]),
            "victim_sets": [[list(v) for v in vs] for vs in self.victim_sets],
            "seed": self.seed, "world_seed": self.world_seed, "world": self.draw.to_json(),
            "budget_s": self.budget_s, "speedup_bound": self.speedup_bound(),
            "summary": {"method": main, **s[main]},
            "methods": {m: {"summary": s[m], "per_search": [r.to_json() for r in self.runs[m]]}
                        for m in self.methods},
        }


def evaluate_team(mission: Any, victim_sets: Sequence[Sequence[tuple[float, float]]], *,
                  searchers: dict[str, Callable[[], Any]], methods: Sequence[str], uavs: int,
                  seed: int, world_seed: int, draw: WorldDraw, plan: KnownPlan | None = None,
                  engine: str = "fast", engine_settings: Any = None, split: str = "assign",
                  progress: Callable[[int], None] | None = None) -> TeamEvaluation:
    """Fly each method with and without sharing for every search (the module docstring)."""
    from rf_world.geometry import FloorPlanGeometry

    plan = plan or KnownPlan.of(mission)
    geometry = FloorPlanGeometry(mission.floorplan)
    names = [n for m in methods for n in (m, f"{m}_alone")]
    runs: dict[str, list[TeamRun]] = {n: [] for n in names}
    bounds: list[tuple[float, float]] = []
    for s, victims in enumerate(victim_sets):
        truth = PhonesWorld(mission=mission, victims=victims, world_seed=(world_seed, s),
                            draw=draw, plan=plan, engine=engine,
                            engine_settings=engine_settings)
        for m in methods:
            for share in (True, False):
                runs[m if share else f"{m}_alone"].append(run_team_search(
                    searchers[m](), team_worlds(truth, uavs), method=m, search=s,
                    search_rng=np.random.default_rng((seed, s)),
                    world_rngs=[np.random.default_rng((world_seed, s, 1, u))
                                for u in range(uavs)],
                    geometry=geometry, share=share, split=split))
        bounds.append((float(tour_of(truth).length_m),
                       max(float(t.shortest_m[plan.start_cell]) for t in truth.truths)))
        if progress is not None:
            progress(1)
    k = len(victim_sets[0]) if victim_sets else 1
    budget = k * plan.mission.search.max_steps * plan.spacing_m / mission.uav.speed_mps
    return TeamEvaluation(mission=mission, plan=plan,
                          victim_sets=[list(v) for v in victim_sets], uavs=uavs,
                          methods=tuple(names), runs=runs, draw=draw, seed=seed,
                          world_seed=world_seed, budget_s=budget, bounds=bounds)


def format_team_summary(summaries: dict[str, dict[str, Any]]) -> str:
    """The terminal table, one row per method (and its not-sharing baseline)."""
    head = (f"{'method':18s} {'searches':>8s} {'found all':>9s} {'false':>6s} "
            f"{'time to all s':>13s} {'total path m':>12s} {'near misses':>11s} {'holds':>6s} "
            f"{'pen':>3s}")
    lines = [head, "-" * len(head)]
    for m, s in summaries.items():
        t = "-" if s["time_to_all_s"] is None else f"{s['time_to_all_s']:.1f}"
        lines.append(f"{m:18s} {s['n_searches']:8d} {s['found_all_rate']:9.1%} "
                     f"{s['false_find_rate']:6.1%} {t:>13s} {s['total_path_m']:12.1f} "
                     f"{s['near_misses']:11d} {s['holds']:6d} {s['wall_penetrations']:3d}")
    return "\n".join(lines)
