"""The cell policy as a searcher: one decision at a time, a function of (policy, observation,
history, rng) alone.

`CellPolicySearcher` is the paper's cell Q-policy behind the `Searcher` interface
(`companion.search.api`), so one flight loop flies it and every other searcher. It imports
nothing of rf_world: a cell policy flies without the building's model.

At every arrival the flight loop takes a fresh RSS reading and `next_decision` says what to do:
stop because the victim is found (the reading is at or above the policy's found threshold), stop
because the step budget is spent, or fly one grid step. The drone is in a navigation cell of the
policy's grid; the step is the policy's greedy action at its encoder's state; when a move from
this cell was just stopped by a wall, it is, as in the paper, another action drawn at random
(from the actions not yet refused here that stay on the grid, with the generator passed in: the
rule of `companion.world.transition`, which training and the evaluation use too; in flight the
walls are found by flying into them). The setpoint is the neighbouring cell's centre in MAVLink
local NED with the yaw of the action's heading (a directional receiver looks where it flies).
Each decision folds its observation into the policy encoder's history (`update`; the flight
loop `reset`s it when a search begins); the `cell` encoder keeps none, so its decisions are pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from companion.policy import Observation, Policy
from companion.search.api import Choice, Observed
from companion.world import transition
from sar_common.actions import ACTION_NAMES, HEADINGS_DEG, step_length_m

__all__ = ["CellPolicySearcher", "Decision", "LoopDetector", "SearchLimits", "SearchProgress",
           "next_decision", "step_length_m"]

LOOP_REASON = "the policy loops (a cell revisited with no random move since)"
STUCK_REASON = "every move refused here"
FOUND_REASON = "RSS at or above the found threshold"


# The step rules' interpreted form (the same source; a test checks it equals the compiled one):
# a decision needs microseconds of them, and the compiled form's first call would load numba
# (a few tenths of a second) in the middle of a flight.
_on_grid_actions = transition.on_grid_actions.py_func
_action_count = transition.action_count.py_func
_replacement = transition.replacement.py_func


@dataclass(frozen=True)
class SearchLimits:
    """When the search stops: RSS at or above `threshold_dbm`, or `max_steps` moves flown."""

    threshold_dbm: float
    max_steps: int

    def __post_init__(self) -> None:
        if self.max_steps <= 0 or not math.isfinite(self.threshold_dbm):
            raise ValueError(f"bad search limits {self}")


@dataclass(frozen=True)
class SearchProgress:
    """What happened so far: moves flown, metres flown, actions refused at the current cell."""

    steps: int = 0
    path_m: float = 0.0
    wall_blocks: int = 0
    blocked_here: frozenset[int] = field(default_factory=frozenset)

    def arrived(self, action: int, spacing_m: float) -> SearchProgress:
        """A move along `action` ended at the next cell."""
        return SearchProgress(self.steps + 1, self.path_m + step_length_m(action, spacing_m),
                              self.wall_blocks, frozenset())

    def blocked(self, action: int) -> SearchProgress:
        """A move along `action` was stopped by a wall; the drone is back at its cell."""
        return SearchProgress(self.steps, self.path_m, self.wall_blocks + 1,
                              self.blocked_here | {action})


@dataclass(frozen=True)
class Decision:
    """`kind` says what to do; for a `move`, the action, the target cell and its setpoint.

    `cell` is the navigation cell the drone is in (`GridMeta.state(iy, ix)`), `target_cell` the
    one the move goes to; `state` is the policy's state there (the encoder's; for `cell`, the
    cell itself; -1 when not encoded). `north_m`/`east_m` are the target's local NED position
    (m), `yaw_deg` the heading to hold (degrees clockwise from north), `random` whether the
    action replaced a refused one.
    """

    kind: Literal["found", "budget", "stuck", "loop", "move"]
    cell: int
    rss_dbm: float | None  # None: no signal (below the receiver's sensitivity)
    action: int = -1
    target_cell: int = -1
    north_m: float = math.nan
    east_m: float = math.nan
    yaw_deg: float = math.nan
    random: bool = False
    state: int = -1

    @property
    def action_name(self) -> str:
        return ACTION_NAMES[self.action] if self.action >= 0 else "-"


def next_decision(policy: Policy, obs: Observation, rss_dbm: float | None,
                  progress: SearchProgress, limits: SearchLimits,
                  rng: np.random.Generator) -> Decision:
    """The next thing the search does, from the drone's position and a fresh reading (dBm;
    None, no signal, is below any threshold)."""
    grid = policy.grid
    cell = grid.cell_at_ned(obs.north_m, obs.east_m)
    state = policy.encoder.update(obs)  # each observation once (`cell`: no history, its cell)
    if rss_dbm is not None and rss_dbm >= limits.threshold_dbm:
        return Decision("found", cell, rss_dbm, state=state)
    if progress.steps >= limits.max_steps:
        return Decision("budget", cell, rss_dbm, state=state)
    on_grid = _on_grid_actions(grid.nx, grid.ny, cell)
    refused = 0
    for a in progress.blocked_here:
        refused |= 1 << a
    if not refused:
        action = policy.act(state)
        if (on_grid >> action) & 1:
            return _move(policy, cell, state, rss_dbm, action, random=False)
    left = _action_count(on_grid & ~refused)
    if not left:
        return Decision("stuck", cell, rss_dbm, state=state)
    action = _replacement(on_grid, refused, int(rng.integers(left)))
    return _move(policy, cell, state, rss_dbm, action, random=True)


def _move(policy: Policy, cell: int, state: int, rss_dbm: float | None, action: int, *,
          random: bool) -> Decision:
    target = policy.grid.neighbour(cell, action)
    if target is None:
        raise ValueError(f"action {ACTION_NAMES[action]} leaves the grid at cell {cell}")
    north, east = policy.grid.target_ned(cell, action)
    return Decision("move", cell, rss_dbm, action=action, target_cell=target, north_m=north,
                    east_m=east, yaw_deg=HEADINGS_DEG[action], random=random, state=state)


class LoopDetector:
    """A cell reached again with no random move since the last visit: the search loops.

    The `cell` policy decides from the cell alone, so such a loop would repeat until the budget
    is spent (the evaluation ends it the same way, as `loop`).
    """

    def __init__(self) -> None:
        self._random = 0
        self._seen: dict[int, int] = {}

    def start(self, state: int) -> None:
        self._seen.setdefault(state, self._random)

    def random_move(self) -> None:
        self._random += 1

    def arrive(self, state: int) -> bool:
        """Record an arrival; True when it closes a loop."""
        looped = self._seen.get(state) == self._random
        self._seen[state] = self._random
        return looped


class CellPolicySearcher:
    """A cell policy (`Policy`, trained for one victim) flown as a `Searcher`.

    Each decision is `next_decision`'s on the cell's centre: found at the policy's threshold,
    the greedy action of the encoder's state, a random replacement (the `reset` generator)
    for a move a wall refused at this cell. A return to a cell with no random move since the
    last visit would repeat for ever: the search gives up (`LOOP_REASON`), as the evaluation
    ends it (`loop`). The step budget is the flight loop's. `resume(cell)` after an
    interruption forgets the loop history (the drone may have been moved).
    """

    name = "cell"

    def __init__(self, policy: Policy) -> None:
        self.policy = policy
        self.limits = SearchLimits(policy.meta.threshold_dbm, 1 << 62)
        self._rng = np.random.default_rng(0)
        self._progress = SearchProgress()
        self._loops = LoopDetector()
        self._at = -1

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self._rng = rng
        self.policy.encoder.reset()  # a new search: an encoder's history starts here
        self.resume(cell)

    def resume(self, cell: int) -> None:
        self._progress = SearchProgress()
        self._loops = LoopDetector()
        self._loops.start(cell)
        self._at = cell

    def decide(self, obs: Observed) -> Choice:
        grid = self.policy.grid
        if obs.blocked:
            action = int(round(obs.heading_deg / 45.0)) % 8
            self._progress = self._progress.blocked(action)
            self._loops.random_move()
        elif obs.cell != self._at:
            self._progress = SearchProgress(self._progress.steps + 1)
            if self._loops.arrive(obs.cell):
                self._at = obs.cell
                return Choice("give_up", reason=LOOP_REASON)
        self._at = obs.cell
        north, east = grid.center_ned(obs.cell)
        d = next_decision(self.policy, Observation(north, east, obs.rss_dbm, obs.heading_deg),
                          obs.rss_dbm, self._progress, self.limits, self._rng)
        if d.kind == "found":
            return Choice("found", reason=FOUND_REASON)
        if d.kind != "move":
            return Choice("give_up", reason=STUCK_REASON)
        return Choice("move", d.action, reason="random" if d.random else "")
