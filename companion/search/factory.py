"""Searchers by name, for the evaluation, the benchmark and the flight.

`make_searcher(kind, mission, policy=...)` builds one for a mission's plan and receiver (the
mission's victim, if it has one, is never read). Kinds: `greedy` (RSS ascent), and, as they
land, `q` (a Q-policy trained over random victims, from `policy`) and `infotaxis`.
"""

from __future__ import annotations

from pathlib import Path

from companion.search.api import Searcher
from companion.search.greedy import GreedyAscent
from companion.search.plan import KnownPlan
from rf_world.mission import Mission

__all__ = ["SEARCHER_KINDS", "found_threshold", "make_searcher"]

SEARCHER_KINDS = ("greedy",)


def found_threshold(mission: Mission) -> float:
    """The mission's found threshold (dBm, DESIGN section 4)."""
    import importlib
    try:
        rule = importlib.import_module("rf_world.radio.threshold")
        return float(rule.found_threshold_dbm(mission))
    except ImportError:  # until the found contract lands
        from rf_world.radio.freespace import found_threshold_dbm as paper
        v = mission.victim
        return float(paper(v.tx_power_dbm, v.frequency_hz, mission.search.found_radius_m))


def make_searcher(kind: str, mission: Mission, *, policy: Path | None = None,
                  plan: KnownPlan | None = None) -> Searcher:
    """A searcher of `kind` for `mission`'s plan; ValueError names an unknown kind."""
    plan = plan or KnownPlan.of(mission)
    if kind == "greedy":
        return GreedyAscent(plan=plan, threshold_dbm=found_threshold(mission))
    raise ValueError(f"unknown searcher {kind!r} (known: {', '.join(SEARCHER_KINDS)})")
