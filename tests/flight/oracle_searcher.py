"""A test searcher that is told where the victim is: it tests the flight loop, not a search.

`companion fly --searcher oracle_searcher:make` (with tests/flight on PYTHONPATH) builds it from
the plan; the target comes from the environment, `ORACLE_VICTIM=X,Y` (plan metres). It flies a
shortest path on the `KnownPlan` to the target's cell (planned again from wherever it finds
itself off that path) and declares found there. With
`ORACLE_BUMP=1` it first tries, once, a move the plan forbids (into a wall) at the first cell of
its path that has one, and expects to be told `blocked=True` at the same cell. Every observation
and choice of the last search (since the last reset) goes to the JSON-lines file `ORACLE_LOG`,
if set, so a test can compare what the searcher decided with what was flown. With
`ORACLE_CRASH_AT=N` its N-th decision since a reset raises `RuntimeError` (a bug in a searcher).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from companion.search.api import Choice, Observed
from companion.search.plan import KnownPlan
from rf_world.mission import Mission
from sar_common.actions import ACTION_DXDY

__all__ = ["BeliefOracle", "OracleSearcher", "make", "make_with_belief", "planned_path"]


def planned_path(plan: KnownPlan, start: int, target: int) -> list[tuple[int, int]]:
    """(cell, action) pairs of a shortest allowed path from `start` to `target` (the lowest
    action index among equal choices: deterministic)."""
    dist = plan.path_m(np.arange(plan.n_cells) == target)
    if not np.isfinite(dist[start]):
        raise ValueError(f"target cell {target} is not reachable from {start}")
    out = []
    cell = start
    while cell != target:
        best = min((a for a in plan.allowed(cell)),
                   key=lambda a: (round(plan.step_m[a] + dist[plan.next_state[cell, a]], 9), a))
        out.append((cell, best))
        cell = int(plan.next_state[cell, best])
    return out


def bump_at(plan: KnownPlan, path: list[tuple[int, int]]) -> tuple[int, int] | None:
    """The first (path index, action) where a move stays on the grid but the plan forbids it."""
    g = plan.grid
    for i, (cell, _) in enumerate(path):
        iy, ix = g.cell(cell)
        for a in (0, 2, 4, 6, 1, 3, 5, 7):  # a straight move into a wall first
            dx, dy = ACTION_DXDY[a]
            on_grid = 0 <= iy + dy < g.ny and 0 <= ix + dx < g.nx
            if on_grid and plan.next_state[cell, a] < 0:
                return i, a
    return None


class OracleSearcher:
    """Follows `planned_path` to `target`, then declares found (a `Searcher`)."""

    name = "oracle"

    def __init__(self, *, plan: KnownPlan, target_xy: tuple[float, float], bump: bool,
                 log: Path | None, crash_at: int = 0) -> None:
        self._plan = plan
        self._crash_at = crash_at
        self._decisions = 0
        self._target = plan.cell_of(*target_xy)
        self._bump = bump
        self._log = log
        self._path: list[tuple[int, int]] = []
        self._i = 0
        self._bump_at: tuple[int, int] | None = None
        self._expect_block = False

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self._path = planned_path(self._plan, cell, self._target)
        self._i = 0
        self._decisions = 0
        self._bump_at = bump_at(self._plan, self._path) if self._bump else None
        if self._log is not None:
            self._log.write_text("")  # a reset begins a search: the log holds the last one
        self._write({"reset": cell, "heading_deg": heading_deg,
                     "path": [list(p) for p in self._path], "bump_at": self._bump_at})

    def decide(self, obs: Observed) -> Choice:
        self._decisions += 1
        if self._decisions == self._crash_at:
            raise RuntimeError(f"oracle: crash at decision {self._decisions}, as asked")
        choice = self._choose(obs)
        self._write({"obs": {"cell": obs.cell, "heading_deg": obs.heading_deg,
                             "rss_dbm": obs.rss_dbm, "blocked": obs.blocked},
                     "choice": {"kind": choice.kind, "action": choice.action,
                                "reason": choice.reason}})
        return choice

    def _choose(self, obs: Observed) -> Choice:
        if self._expect_block:
            self._expect_block = False
            if not obs.blocked:
                return Choice("give_up", reason="a move into a wall was not reported blocked")
        elif obs.blocked:
            return Choice("give_up", reason="an allowed move was reported blocked")
        if obs.cell == self._target:
            return Choice("found", reason="the oracle's target cell")
        if self._i >= len(self._path) or self._path[self._i][0] != obs.cell:
            # Somewhere else (a restarted autopilot puts the drone back at the take-off
            # point): plan again from here, as a searcher keeps what it knows.
            self._path = planned_path(self._plan, obs.cell, self._target)
            self._i = 0
            self._write({"replan": obs.cell})
        if self._bump_at is not None and self._bump_at[0] == self._i:
            action = self._bump_at[1]
            self._bump_at = None
            self._expect_block = True
            return Choice("move", action, reason="into a wall, on purpose")
        action = self._path[self._i][1]
        self._i += 1
        return Choice("move", action)

    def _write(self, record: dict[str, object]) -> None:
        if self._log is not None:
            with open(self._log, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(record) + "\n")


def make(mission: Mission) -> OracleSearcher:
    """`--searcher oracle_searcher:make`: the target from `ORACLE_VICTIM=X,Y`."""
    x, y = (float(v) for v in os.environ["ORACLE_VICTIM"].split(","))
    log = os.environ.get("ORACLE_LOG")
    return OracleSearcher(plan=KnownPlan.of(mission), target_xy=(x, y),
                          bump=os.environ.get("ORACLE_BUMP") == "1",
                          log=Path(log) if log else None,
                          crash_at=int(os.environ.get("ORACLE_CRASH_AT", "0")))


class BeliefOracle(OracleSearcher):
    """The oracle with a posterior to show (`belief()`, the optional method the flight
    reports as `sar/<uav>/belief`): a Gaussian around its target, narrower at each decision."""

    def decide(self, obs: Observed) -> Choice:
        self._decisions = getattr(self, "_decisions", 0) + 1
        return super().decide(obs)

    def belief(self) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
        xy = self._plan.xy
        tx, ty = xy[self._target]
        sigma = 20.0 / (1 + getattr(self, "_decisions", 0))
        p = np.exp(-((xy[:, 0] - tx) ** 2 + (xy[:, 1] - ty) ** 2) / (2 * sigma ** 2))
        return xy, p / p.sum(), (float(tx), float(ty))


def make_with_belief(mission: Mission) -> BeliefOracle:
    """`--searcher oracle_searcher:make_with_belief`: `make`'s oracle that shows a belief."""
    x, y = (float(v) for v in os.environ["ORACLE_VICTIM"].split(","))
    return BeliefOracle(plan=KnownPlan.of(mission), target_xy=(x, y), bump=False, log=None)
