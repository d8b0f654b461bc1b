"""Searchers by name, for the evaluation, the benchmark and the flight.

`make_searcher(kind, mission, policy=...)` builds one for a mission's plan and receiver (the
mission's victim, if it has one, is never read). Kinds: `q` (a Q-policy trained over random
victims, from `policy`), `descent` (the posterior-expected path distance, followed without a
learned table), `sa_infotaxis` (space-aware infotaxis), `infotaxis` and `greedy` (RSS
ascent). The belief searchers build (or load from the cache) the plan's model first.
"""

from __future__ import annotations

from pathlib import Path

from companion.search.api import Searcher
from companion.search.greedy import GreedyAscent
from companion.search.kinds import SEARCHER_KINDS
from companion.search.plan import KnownPlan
from rf_world.compiled import CompiledMission
from rf_world.mission import Mission

__all__ = ["SEARCHER_KINDS", "make_searcher"]



def make_searcher(kind: str, mission: Mission | CompiledMission, *, policy: Path | None = None,
                  plan: KnownPlan | None = None, cache_dir: str | None = None) -> Searcher:
    """A searcher of `kind` for `mission`'s plan; ValueError names an unknown kind.

    Everything it needs is read from the compiled mission of `plan` (made here when not
    given): the grid, the threshold, the plan model's inputs, the receiver."""
    plan = plan or KnownPlan.of(mission)
    world = plan.world
    threshold = world.search_threshold_dbm
    if kind == "greedy":
        return GreedyAscent(plan=plan, threshold_dbm=threshold)
    if kind in ("q", "descent", "infotaxis", "sa_infotaxis"):
        from companion.search.belief import BeliefParams
        from companion.search.model import plan_model_for
        from companion.search.searchers import DescentSearcher, InfotaxisSearcher, QSearcher

        model = plan_model_for(world, plan=plan, cache_dir=cache_dir)
        sens = world.mission.uav.receiver.sensitivity_dbm
        if kind == "q":
            if policy is None:
                raise ValueError("the q searcher needs a policy file (--policy g.npz)")
            from companion.search.training import load_random_policy

            q, meta = load_random_policy(policy, world.mission)
            return QSearcher(plan=plan, model=model, q=q, encoder=meta["encoder"],
                             params=BeliefParams(**meta["belief"]), sensitivity_dbm=sens,
                             threshold_dbm=threshold, tabu=float(meta["hyper"]["tabu"]))
        if kind == "descent":
            return DescentSearcher(plan=plan, model=model, params=BeliefParams(),
                                   sensitivity_dbm=sens, threshold_dbm=threshold)
        return InfotaxisSearcher(plan=plan, model=model, params=BeliefParams(),
                                 sensitivity_dbm=sens, threshold_dbm=threshold,
                                 space_aware=kind == "sa_infotaxis")
    raise ValueError(f"unknown searcher {kind!r} (known: {', '.join(SEARCHER_KINDS)})")
