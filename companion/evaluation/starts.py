"""`evaluate(world, policy)`: fly the policy and the baselines from many starts and measure."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.evaluation.flights import (
    Flight,
    fly_greedy_rss,
    fly_policy,
    fly_shortest,
    segments_clear,
)
from companion.evaluation.metrics import StartFigures, Summary, spl, summarise
from companion.policy import Policy
from companion.training.world import SimWorld

__all__ = ["METHODS", "Evaluation", "evaluate", "start_states"]

METHODS = ("q_policy", "greedy_rss", "shortest")


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Per-start figures and summaries of every method, and the flights themselves."""

    world: SimWorld
    policy: Policy | None
    starts: str
    rows: dict[str, list[StartFigures]]
    summaries: dict[str, Summary]
    flights: dict[str, list[Flight]]

    def to_json(self, with_paths: bool | None = None) -> dict[str, Any]:
        """docs/DESIGN.md section 9, the shape every evaluation shares: `summary` names the main
        method (the Q-policy when flown) with its figures, `methods` holds every method's
        `summary` and rows; `per_start` repeats the main method's rows (the section's
        per-start figures)."""
        m = self.world.mission
        with_paths = self.starts == "mission" if with_paths is None else with_paths
        spec = self.world.grid.spec

        def rows(method: str) -> list[dict[str, Any]]:
            out = []
            for r, f in zip(self.rows[method], self.flights[method], strict=True):
                d = r.to_json()
                if with_paths:
                    d["path_xy"] = [list(spec.center(*divmod(s, spec.nx))) for s in f.states]
                out.append(d)
            return out

        main = "q_policy" if "q_policy" in self.rows else next(iter(self.rows))
        s = self.summaries[main]
        out: dict[str, Any] = {
            "mission": {"name": m.name, "sha256": m.sha256},
            "threshold_dbm": self.world.threshold_dbm,
            "starts": self.starts,
            "found_rule": "reading at the heading flown >= threshold_dbm",
            "shortest_rule": "8-connected grid, diagonal sqrt(2) x spacing, no corner cutting, "
                             "to the nearest cell whose best-heading RSS counts as found",
            "optimum_rule": "the same grid, to a move whose reading at the heading flown "
                            "counts as found (the flight's found test)",
            "summary": {"method": main, "success_rate": s.success_rate,
                        "mean_ratio": s.mean_ratio, "spl": s.spl, **s.to_json()},
            "per_start": rows(main),
            "methods": {k: {"summary": self.summaries[k].to_json(), "per_start": rows(k)}
                        for k in self.rows},
        }
        if self.policy is not None:
            meta = self.policy.meta
            out["policy"] = {"algorithm": meta.algorithm, "episodes": meta.episodes,
                             "seed": meta.seed, "encoder": meta.encoder,
                             "antenna": meta.antenna, "frequency_hz": meta.frequency_hz,
                             "train_wall_s": meta.train_wall_s, "hyper": dict(meta.hyper)}
        return out


def start_states(world: SimWorld, starts: str) -> list[int]:
    """`mission`: uav.start then search.eval_starts; `all`: every free cell that can reach a
    found cell and is not found itself (`SimWorld.search_starts`)."""
    if starts == "mission":
        out = [world.mission_start]
        for x, y in world.mission.search.eval_starts:
            s = world.state_of(x, y)
            if s not in out:
                out.append(s)
        return out
    if starts == "all":
        return [int(s) for s in world.search_starts()]
    raise ValueError(f"starts must be mission or all, got {starts!r}")


def _figures(world: SimWorld, method: str, flight: Flight, penetrations: int) -> StartFigures:
    spec = world.grid.spec
    cell = divmod(flight.start, spec.nx)
    path = flight.path_m(world)
    shortest = float(world.shortest_m[flight.start])
    ratio = path / shortest if flight.success and shortest > 0 else None
    return StartFigures(
        method=method, start_xy=spec.center(*cell), start_cell=(int(cell[0]), int(cell[1])),
        success=flight.success, outcome=flight.outcome, steps=flight.steps, path_m=path,
        shortest_m=shortest, ratio=ratio, spl=spl(flight.success, shortest, path),
        optimum_m=float(world.shortest_reading_m[flight.start]),
        wall_blocks=flight.wall_blocks, wall_penetrations=int(penetrations),
        flight_time_s=path / world.mission.uav.speed_mps, compute_s=flight.compute_s)


def evaluate(world: SimWorld, policy: Policy | None, starts: str = "mission", *,
             seed: int = 0, baselines: bool = True) -> Evaluation:
    """Fly the policy (if any) and, with `baselines`, greedy RSS ascent and the shortest path.

    `seed` seeds the generator of the random replacement after a wall block.
    """
    states = start_states(world, starts)
    flights: dict[str, list[Flight]] = {}
    if policy is not None:
        rng = np.random.default_rng(seed)
        flights["q_policy"] = [fly_policy(world, policy, s, rng) for s in states]
    if baselines:
        flights["greedy_rss"] = [fly_greedy_rss(world, s) for s in states]
        flights["shortest"] = [fly_shortest(world, s) for s in states]
    rows: dict[str, list[StartFigures]] = {}
    for method, fl in flights.items():
        pen = segments_clear(world, fl)
        rows[method] = [_figures(world, method, f, p) for f, p in zip(fl, pen, strict=True)]
    summaries = {k: summarise(k, v) for k, v in rows.items()}
    return Evaluation(world=world, policy=policy, starts=starts, rows=rows,
                      summaries=summaries, flights=flights)
