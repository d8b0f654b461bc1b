"""No reading, however absurd, crashes the belief or its searchers (issue 17: a finite RSS of
+-1e308 dBm raised ZeroDivisionError in the belief update)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.search.api import Observed
from companion.search.factory import make_searcher
from companion.search.model import plan_model_for
from companion.search.plan import KnownPlan
from companion.search.searchers import BeliefCore, QSearcher
from rf_world.mission import Mission
from sar_common.radio_limits import RSS_MAX_DBM

EXTREMES = (1e308, -1e308, 1e9, -1e9, 300.0, math.inf, -math.inf, RSS_MAX_DBM, -200.0,
            5e-324, -50.0, None)


def _searchers(door: Mission):  # type: ignore[no-untyped-def]
    plan = KnownPlan.of(door)
    searchers = [make_searcher(kind, door, plan=plan) for kind in ("descent", "sa_infotaxis",
                                                                   "infotaxis")]
    core = searchers[0].core  # type: ignore[attr-defined]
    searchers.append(QSearcher(plan=plan, model=core.model, q=np.zeros((108, 8)),
                               encoder="belief", params=core.params,
                               sensitivity_dbm=core.sens, threshold_dbm=core.threshold))
    return plan, searchers


def test_searchers_take_every_extreme_reading(door: Mission) -> None:
    plan, searchers = _searchers(door)
    start = plan.start_cell
    for searcher in searchers:
        rng = np.random.default_rng(0)
        searcher.reset(start, 0.0, rng)
        cell = start
        for k in range(3 * len(EXTREMES)):
            rss = EXTREMES[k % len(EXTREMES)]
            choice = searcher.decide(Observed(cell, 45.0 * (k % 8), rss))
            p = searcher.core.p  # type: ignore[attr-defined]
            assert np.all(np.isfinite(p)) and abs(p.sum() - 1.0) < 1e-9, (searcher.name, rss)
            assert np.all(np.isfinite(searcher.core.logw)), (searcher.name, rss)  # type: ignore[attr-defined]
            if choice.kind != "move":
                break
            cell = int(plan.next_state[cell, choice.action])
            assert cell >= 0


def _folded(core: BeliefCore, cell: int, readings: list[float | None]) -> np.ndarray:
    core.reset()
    for k, rss in enumerate(readings):
        core.observe(Observed(cell, 90.0 * k, rss))
    return core.logw.copy()


def test_below_the_sensitivity_is_no_signal_and_above_the_maximum_is_the_maximum(
        door: Mission) -> None:
    _plan, searchers = _searchers(door)
    core = searchers[0].core  # type: ignore[attr-defined]
    cell = core.plan.start_cell
    sens = core.sens
    none = _folded(core, cell, [None, -60.0, None])
    assert np.array_equal(_folded(core, cell, [sens - 1.0, -60.0, -1e308]), none)
    top = _folded(core, cell, [RSS_MAX_DBM, -60.0, RSS_MAX_DBM])
    assert np.array_equal(_folded(core, cell, [1e308, -60.0, 300.0]), top)
    # The differential is not empty: a real reading does move the belief.
    assert not np.array_equal(none, top)


@pytest.mark.parametrize("rss", [1e308, -1e308])
def test_the_plan_model_belief_of_issue_17(door: Mission, rss: float) -> None:
    """The issue's reproduction: one reading of +-1e308 dBm on a fresh belief."""
    plan = KnownPlan.of(door)
    searcher = make_searcher("descent", door, plan=plan)
    start = plan.start_cell
    searcher.reset(start, 0.0, np.random.default_rng(0))
    choice = searcher.decide(Observed(start, 0.0, rss))
    assert choice.kind in ("move", "found", "give_up")
    assert plan_model_for(door, plan=plan).n_cand == searcher.core.p.size  # type: ignore[attr-defined]
