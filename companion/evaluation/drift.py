"""Searches flown on a drifting position estimate (issue 17): the evaluation's model of odometry.

The searcher navigates the plan's cells as `run_search` flies it, but the drone's position is an
estimate (`sar_common.odometry.OdometryDrift`): it flies each move to the cell centre *as it
estimates it*, so it truly ends up at the centre minus the estimate's offset, and the offset
grows with the distance flown. The world keeps to the truth: a move is checked against the walls
(the one wall rule, `FloorPlanGeometry.travel`) along the true segment, a wall that stops it is
a wall block (the drone flies back to where it came from, and the searcher is told), a reading is
taken at the grid cell nearest the true position, and a declaration is a success when the true
position is within the found radius of the victim. With no drift this is `run_search` exactly
(tests/unknown/test_drift_eval.py).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.evaluation.truth import TruthWorld
from companion.evaluation.victims import SearchRun, _run
from companion.search.api import Observed, Searcher
from sar_common.odometry import OdometryDrift

__all__ = ["Drift", "run_drifting_search"]


@dataclass(frozen=True)
class Drift:
    """The odometry's drift in an evaluation: `pct` % of the distance flown, its direction
    decorrelating over `corr_m` metres flown, drawn from (`seed`, victim, 2)."""

    pct: float
    seed: int = 0
    corr_m: float = 20.0

    def run_search(self, searcher: Searcher, truth: TruthWorld, **kw: Any) -> SearchRun:
        """`run_search`'s signature and result, flown on this drift."""
        return run_drifting_search(searcher, truth, drift=self, **kw)


def run_drifting_search(searcher: Searcher, truth: TruthWorld, *, drift: Drift, method: str,
                        victim: int, search_rng: np.random.Generator,
                        world_rng: np.random.Generator, geometry: Any,
                        max_steps: int | None = None,
                        start_heading_deg: float = 0.0) -> SearchRun:
    """Fly `searcher` from the plan's start on a drifting estimate (the module docstring)."""
    plan = truth.plan
    mission = plan.mission
    max_steps = max_steps or mission.search.max_steps
    odo = OdometryDrift(pct=drift.pct, rng=np.random.default_rng((drift.seed, victim, 2)),
                        corr_m=drift.corr_m)
    cell, heading = plan.start_cell, float(start_heading_deg)
    here = (float(plan.xy[cell, 0]), float(plan.xy[cell, 1]))  # the truth
    cells = [cell]
    searcher.reset(cell, heading, search_rng)
    obs = Observed(cell, heading, truth.reading(plan.cell_of(*here), heading, world_rng), False)
    blocks, path, times = 0, 0.0, []
    outcome, declared, reason = "budget", None, ""
    while len(cells) - 1 < max_steps:
        t0 = time.perf_counter()
        choice = searcher.decide(obs)
        times.append(time.perf_counter() - t0)
        if choice.kind == "found":
            declared = cell
            d = math.hypot(here[0] - truth.victim_xy[0], here[1] - truth.victim_xy[1])
            outcome = "found" if d <= mission.search.found_radius_m + 1e-9 else "false_find"
            reason = choice.reason
            break
        if choice.kind == "give_up":
            outcome, reason = "give_up", choice.reason
            break
        a = choice.action
        heading = 45.0 * a
        nxt = int(plan.next_state[cell, a])
        blocked = nxt < 0
        if not blocked:
            goal = odo.truth(float(plan.xy[nxt, 0]), float(plan.xy[nxt, 1]))
            want = math.hypot(goal[0] - here[0], goal[1] - here[1])
            went = geometry.travel(here, goal, mission.uav.radius_m) if want > 0 else 0.0
            if went < want - 1e-6:  # a true wall the estimate did not expect: there and back
                blocked = True
                for sign in (1.0, -1.0):
                    odo.moved(sign * (goal[0] - here[0]) * went / want,
                              sign * (goal[1] - here[1]) * went / want)
                path += 2.0 * went
            else:
                odo.moved(goal[0] - here[0], goal[1] - here[1])
                path += want
                cell = nxt
                cells.append(cell)
                here = odo.truth(float(plan.xy[nxt, 0]), float(plan.xy[nxt, 1]))
        if blocked:
            blocks += 1
            if blocks > max_steps:
                outcome, reason = "stuck", f"{blocks} wall blocks"
                break
        obs = Observed(cell, heading, truth.reading(plan.cell_of(*here), heading, world_rng),
                       blocked)
    run = _run(method, victim, truth, cells, outcome=outcome, declared=declared, path_m=path,
               blocks=blocks, times=times, geometry=geometry, reason=reason)
    # Where the drone truly declared and ended, not the cells it believed it was in.
    return dataclasses.replace(run, end_xy=here,
                               declared_xy=None if declared is None else here)
