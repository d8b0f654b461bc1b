"""`companion eval MISSION --victims random:N --per-search K`: every method, N searches of K.

Search s's world is seeded by (world_seed, s): victim j's shadowing field from
(world_seed, s, j), the frames and readings from (world_seed, s, 1) (the same stream for every
method); the searcher's generator from (seed, s). The methods are the factory's belief
searchers, each wrapped in a `MultiSearcher` (`companion.search.multi`), `cell_oracle` (a
cell policy per true victim, flown in the order of the shortest tour) and `shortest` (the
tour itself). K = 1 is `victims.evaluate_unknown`: one phone without an id, read at every pose,
exactly today's evaluation (its JSON gains the issue's keys, computed from the same runs).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.evaluation.several import (
    PhoneOutcome,
    PhonesRun,
    PhonesWorld,
    run_phones_search,
    summarise_phones,
    tour_of,
)
from companion.evaluation.truth import WorldDraw
from companion.search.api import Choice, Observed
from companion.search.plan import KnownPlan

__all__ = ["ChainedOracle", "PhonesEvaluation", "evaluate_phones"]


class ChainedOracle:
    """The cell oracle for several victims: one trained cell policy per victim, flown to each
    in turn (`order`), each declared on arrival at its truly-found cell."""

    name = "cell_oracle"

    def __init__(self, oracles: Sequence[Any], ids: Sequence[str]) -> None:
        self._oracles = list(oracles)
        self._ids = list(ids)

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self._rng = rng
        self._k = 0
        self._oracles[0].reset(cell, heading_deg, rng)

    def decide(self, obs: Observed) -> Choice:
        choice = self._oracles[self._k].decide(obs)
        if choice.kind != "found":
            return choice
        tx_id = self._ids[self._k]
        self._k += 1
        final = self._k == len(self._oracles)
        if not final:
            self._oracles[self._k].reset(obs.cell, obs.heading_deg, self._rng)
        return Choice("found", reason=choice.reason, tx_id=tx_id, final=final)


def _tour_run(world: PhonesWorld, tour: Any, *, search: int, geometry: Any) -> PhonesRun:
    """The `shortest` method: the tour flown exactly (ratio 1 when every disc is reachable)."""
    reachable = np.isfinite(tour.length_m)
    victims = tuple(PhoneOutcome(i, t.victim_xy, "found" if reachable else "missed",
                                 None, None, None)
                    for i, t in zip(world.ids, world.truths, strict=True))
    return PhonesRun(method="shortest", search=search, victims=victims,
                     end="final" if reachable else "give_up", steps=0,
                     path_m=float(tour.length_m) if reachable else 0.0,
                     tour_m=float(tour.length_m), wall_blocks=0, wall_penetrations=0,
                     frames_sent=0, frames_lost=0, decisions=0, decision_ms_median=0.0)


@dataclass(frozen=True, eq=False)
class PhonesEvaluation:
    """Every method's searches of K victims each, and what they were judged in."""

    mission: Any
    plan: KnownPlan
    victim_sets: list[list[tuple[float, float]]]
    methods: tuple[str, ...]
    runs: dict[str, list[PhonesRun]]
    draw: WorldDraw
    seed: int
    world_seed: int
    interference: bool
    notes: dict[str, Any]

    @property
    def victims(self) -> list[tuple[float, float]]:
        return [v for s in self.victim_sets for v in s]

    def summaries(self) -> dict[str, dict[str, Any]]:
        return {m: summarise_phones(self.runs[m]) for m in self.methods}

    def to_json(self, with_paths: bool = False) -> dict[str, Any]:
        s = self.summaries()
        main = self.methods[0]
        m = self.mission
        return {
            "mission": {"name": m.name, "sha256": m.sha256},
            "per_search": len(self.victim_sets[0]) if self.victim_sets else 0,
            "victim_sets": [[list(v) for v in vs] for vs in self.victim_sets],
            "seed": self.seed, "world_seed": self.world_seed, "world": self.draw.to_json(),
            "interference": self.interference,
            "success_rule": "each declaration is judged on the phone it names: within "
                            "search.found_radius_m (horizontal) of that victim found, "
                            "elsewhere a false find of it; found_all: every victim found",
            "tour_rule": "shortest path from the start entering every victim's found disc "
                         "(8-connected grid, no corner cutting), exact for K <= 6",
            "summary": {"method": main, **s[main]},
            "methods": {k: {"summary": s[k],
                            "per_search": [r.to_json(self.plan.xy if with_paths else None)
                                           for r in self.runs[k]]} for k in self.methods},
            "notes": self.notes,
        }


def evaluate_phones(mission: Any, victim_sets: Sequence[Sequence[tuple[float, float]]], *,
                    searchers: dict[str, Callable[[], Any]], methods: Sequence[str], seed: int,
                    world_seed: int, draw: WorldDraw, engine: str = "fast",
                    engine_settings: Any = None, plan: KnownPlan | None = None,
                    oracle_episodes: int | None = None, interference: bool = True,
                    progress: Callable[[int], None] | None = None) -> PhonesEvaluation:
    """Fly every method for every search (the module docstring); K >= 2 victims per search."""
    from companion.evaluation.oracle import DEFAULT_EPISODES, OracleTrainer
    from companion.search.multi import MultiSearcher
    from rf_world.geometry import FloorPlanGeometry

    plan = plan or KnownPlan.of(mission)
    geometry = FloorPlanGeometry(mission.floorplan)
    trainer = OracleTrainer(episodes=oracle_episodes or DEFAULT_EPISODES)
    runs: dict[str, list[PhonesRun]] = {m: [] for m in methods}
    multi = {m: MultiSearcher(searchers[m]()) for m in methods
             if m not in ("cell_oracle", "shortest")}
    for s, victims in enumerate(victim_sets):
        world = PhonesWorld(mission=mission, victims=victims, world_seed=(world_seed, s),
                            draw=draw, plan=plan, engine=engine,
                            engine_settings=engine_settings, interference=interference)
        tour = tour_of(world)
        for method in methods:
            if method == "shortest":
                runs[method].append(_tour_run(world, tour, search=s, geometry=geometry))
                continue
            if method == "cell_oracle":
                searcher: Any = ChainedOracle(
                    [trainer.searcher(world.truths[j]) for j in tour.order],
                    [world.ids[j] for j in tour.order])
            else:
                searcher = multi[method]
            runs[method].append(run_phones_search(
                searcher, world, method=method, search=s,
                search_rng=np.random.default_rng((seed, s)),
                world_rng=np.random.default_rng((world_seed, s, 1)), geometry=geometry,
                tour_m=tour.length_m))
        if progress is not None:
            progress(1)
    notes: dict[str, Any] = {
        "frames": "each phone: the mission's default traffic (rf_world.mission.Traffic), on "
                  "the mission's carrier" + ("" if interference else
                                             ", each on a carrier of its own (no collisions)")}
    if "cell_oracle" in methods:
        notes["cell_oracle"] = trainer.describe()
    return PhonesEvaluation(mission=mission, plan=plan,
                            victim_sets=[list(v) for v in victim_sets], methods=tuple(methods),
                            runs=runs, draw=draw, seed=seed, world_seed=world_seed,
                            interference=interference, notes=notes)
