"""Flying a search in the simulated world: the Q-policy and the two baselines.

All three use `SimWorld`'s transition table (the one wall rule) and the flight's found rule: the
search ends when the reading at the heading flown, rss[a % H, cell], reaches the threshold; the
step rules are `companion.world.transition`'s. The Q-policy is flown the way `companion fly`
flies it (companion.flight.search): the greedy action at the policy's state of the current cell;
a move the wall rule refuses counts as a wall block (not as a step) and is replaced by a random
action not yet refused at this cell among those that stay on the grid (seeded generator). A
return to a cell with no random decision since the last visit repeats forever: it ends the
search early as a `loop` (it would otherwise spend the budget).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from companion.policy import Observation, Policy
from companion.training.world import SimWorld
from companion.world.transition import (
    action_count,
    is_found,
    move,
    on_grid_actions,
    reading,
    replacement,
)
from sar_common.actions import HEADINGS_DEG

__all__ = ["Flight", "fly_greedy_rss", "fly_policy", "fly_shortest", "segments_clear"]


@dataclass(frozen=True)
class Flight:
    """One flown search: the visited states (start first) and how it ended.

    `actions[i]` took `states[i]` to `states[i+1]`. `outcome`: found, budget, loop, stuck
    (every move refused), local_max (greedy ascent sees no better neighbour), unreachable.
    """

    start: int
    states: tuple[int, ...]
    actions: tuple[int, ...]
    outcome: str
    wall_blocks: int
    compute_s: float

    @property
    def success(self) -> bool:
        return self.outcome == "found"

    @property
    def steps(self) -> int:
        return len(self.actions)

    def path_m(self, world: SimWorld) -> float:
        return float(sum(world.step_len_m[a] for a in self.actions))


def fly_policy(world: SimWorld, policy: Policy, start: int, rng: np.random.Generator,
               max_steps: int | None = None) -> Flight:
    """Fly `policy` greedily from cell `start` (see the module docstring for the rules)."""
    max_steps = max_steps or world.mission.search.max_steps
    nxt = world.next_state
    grid = policy.grid
    encoder = policy.encoder
    states: list[int] = [start]
    actions: list[int] = []
    s = start
    blocks = 0
    last_visit = {start: 0}
    random_count = 0
    random_at_visit = {start: 0}
    compute = 0.0
    if world.start_rss[s] >= world.threshold_dbm:
        return Flight(start, (start,), (), "found", 0, 0.0)
    encoder.reset()
    state = encoder.update(Observation(*grid.center_ned(s), rss_dbm=float(world.start_rss[s])))
    outcome = "budget"
    while len(actions) < max_steps:
        t0 = time.perf_counter()
        a = policy.act(state)
        compute += time.perf_counter() - t0
        refused = 0
        while move(nxt, s, a) < 0:
            blocks += 1
            refused |= 1 << a
            options = on_grid_actions(grid.nx, grid.ny, s)
            left = action_count(options & ~refused)
            if not left:
                return Flight(start, tuple(states), tuple(actions), "stuck", blocks, compute)
            a = replacement(options, refused, int(rng.integers(left)))
            random_count += 1
        s = move(nxt, s, a)
        states.append(s)
        actions.append(a)
        t0 = time.perf_counter()
        state = encoder.update(Observation(*grid.center_ned(s), rss_dbm=reading(world.rss, a, s),
                                           heading_deg=HEADINGS_DEG[a]))
        compute += time.perf_counter() - t0
        if is_found(world.rss, a, s, world.threshold_dbm):
            outcome = "found"
            break
        if s in last_visit and random_at_visit[s] == random_count:
            outcome = "loop"
            break
        last_visit[s] = len(actions)
        random_at_visit[s] = random_count
    return Flight(start, tuple(states), tuple(actions), outcome, blocks, compute)


def fly_greedy_rss(world: SimWorld, start: int, max_steps: int | None = None) -> Flight:
    """Greedy RSS ascent: fly to the allowed neighbour with the highest reading, if higher.

    The baseline knows the reading it would get one step ahead (as if it probed each
    neighbour); it stops at a local maximum of the reading, where it would oscillate.
    """
    max_steps = max_steps or world.mission.search.max_steps
    nxt = world.next_state
    s = start
    reading = world.start_rss[s]
    states: list[int] = [start]
    actions: list[int] = []
    t0 = time.perf_counter()
    outcome = "budget"
    if reading >= world.threshold_dbm:
        outcome = "found"
    while outcome == "budget" and len(actions) < max_steps:
        best_a, best_r = -1, -np.inf
        for a in range(8):
            t = nxt[s, a]
            if t >= 0 and world.rss[a % world.n_headings, t] > best_r:
                best_a, best_r = a, float(world.rss[a % world.n_headings, t])
        if best_a < 0 or best_r <= reading:
            outcome = "local_max"
            break
        s = int(nxt[s, best_a])
        reading = best_r
        states.append(s)
        actions.append(best_a)
        if reading >= world.threshold_dbm:
            outcome = "found"
    return Flight(start, tuple(states), tuple(actions), outcome, 0, time.perf_counter() - t0)


def fly_shortest(world: SimWorld, start: int) -> Flight:
    """The shortest collision-free path to the nearest found cell (docs/DESIGN.md section 9.1).

    Walks down `world.shortest_m` (one Dijkstra for all starts), choosing among equally short
    continuations the lowest (distance, state) as `SearchGrid.shortest_path` does. Its
    `found` means reaching a found cell, whatever the heading of the last move.
    """
    t0 = time.perf_counter()
    dist = world.shortest_m
    if not np.isfinite(dist[start]):
        return Flight(start, (start,), (), "unreachable", 0, time.perf_counter() - t0)
    states, actions = [start], []
    s = start
    while dist[s] > 0:
        _d, t, a = min((dist[t] + world.step_len_m[a], int(t), a)
                       for a, t in enumerate(world.next_state[s]) if t >= 0)
        states.append(t)
        actions.append(a)
        s = t
    return Flight(start, tuple(states), tuple(actions), "found", 0, time.perf_counter() - t0)


def segments_clear(world: SimWorld, flights: list[Flight]) -> NDArray[np.int64]:
    """Wall penetrations per flight: flown segments the wall rule (geometry) does not clear.

    Checked independently of the move table, with `FloorPlanGeometry.travel_many` over every
    distinct segment at once.
    """
    spec = world.grid.spec
    edges: dict[tuple[int, int], int] = {}
    for f in flights:
        for a, b in zip(f.states, f.states[1:], strict=False):
            edges.setdefault((a, b), len(edges))
    if not edges:
        return np.zeros(len(flights), dtype=np.int64)
    pairs = np.array(list(edges), dtype=np.int64)
    ay, ax = np.divmod(pairs[:, 0], spec.nx)
    by, bx = np.divmod(pairs[:, 1], spec.nx)
    s = spec.spacing_m
    a_xy = np.column_stack([spec.origin_x + ax * s, spec.origin_y + ay * s])
    b_xy = np.column_stack([spec.origin_x + bx * s, spec.origin_y + by * s])
    go = world.grid.geometry.travel_many(a_xy, b_xy, world.mission.uav.radius_m)
    bad = go < np.linalg.norm(b_xy - a_xy, axis=1) - 1e-9
    out = np.zeros(len(flights), dtype=np.int64)
    for i, f in enumerate(flights):
        out[i] = sum(int(bad[edges[(a, b)]])
                     for a, b in zip(f.states, f.states[1:], strict=False))
    return out
