"""A team of drones sharing one search for several phones, in the simulated world (issue 19).

`run_team_search` flies U drones against one `PhonesWorld`'s truth in synchronous rounds: every
drone arrives, reads every phone, and the round's moves are decided and flown together.

- **Sharing** (`share=True`): every observation (drone, cell, heading, per-phone readings)
  goes into one set of per-phone posteriors, folded in drone order within a round, so every
  drone that received the same observations holds the same posterior: no planner, no
  agreement messages. Each drone declares on the shared posterior at its own cell and on its
  own last few readings of that phone (the stop rule of `BeliefCore`); a phone declared by one
  drone is never searched again by any. Without sharing (`share=False`, the baseline) each
  drone is a `MultiSearcher` alone; the team's find of a phone is the first drone's declaration
  of it.
- **Who goes where** (`split`): `assign` gives each drone a different phone, greedily on the
  posterior-expected path distance (the least drone-phone cost first, ties by drone order),
  and drones beyond the phones left go for the nearest; drones that share a phone (or the
  scout's "not heard yet" posterior before any phone is heard) split its posterior in a
  Voronoi partition on the plan's path metric: each moves on the candidates closer to it than
  to the others (`nearest`: no split, every drone on its nearest phone's whole posterior).
  Both are functions of the shared state only.
- **No two in one place**: a drone's move is refused (it holds in its cell) when its segment
  comes within `2 x uav.radius_m` of another drone's at the same time (both flown together at
  `uav.speed_mps`; a drone holding is a point) or ends in a cell another holds or has taken in
  this round (drones move in order of priority: drone 1 first). After `patience` rounds held, a
  drone takes a random conflict-free move instead.
- **Near misses** are counted on what was flown, the same geometry: two drones' simultaneous
  positions closer than `2 x uav.radius_m`. The count must be 0.
- **Budget**: K x `search.max_steps` rounds, as for one drone (`several.run_phones_search`).
- **Time**: a round lasts its longest move at `uav.speed_mps` (a grid spacing's time when
  nobody moves); `time_to_all_s` is the sim time of the declaration that completed the set of
  victims found. Each drone's receiver draws its own frames from the world's phones (a
  simplification: the per-receiver statistics are the frame model's; the coincidence of one
  frame at several receivers is not modelled).
"""

from __future__ import annotations

import copy
import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.evaluation.several import PhoneOutcome, PhonesWorld, judge
from companion.evaluation.victims import penetrations
from companion.search.api import Observed
from companion.search.belief import mass_near
from companion.search.features import declares
from companion.search.multi import MultiSearcher

__all__ = ["SPLITS", "TeamRun", "run_team_search", "segment_gap_m", "summarise_team",
           "team_starts", "team_worlds"]

SPLITS = ("assign", "nearest")


def segment_gap_m(a0: Any, a1: Any, b0: Any, b1: Any) -> float:
    """The least distance between two points moving at once from a0 to a1 and b0 to b1 over the
    same interval (linear in time)."""
    p = np.asarray(a0, float) - np.asarray(b0, float)
    v = (np.asarray(a1, float) - np.asarray(a0, float)) - (np.asarray(b1, float)
                                                           - np.asarray(b0, float))
    vv = float(v @ v)
    t = 0.0 if vv == 0 else min(1.0, max(0.0, -float(p @ v) / vv))
    return float(np.hypot(*(p + t * v)))


@dataclass(frozen=True)
class TeamRun:
    """One search of K phones by U drones."""

    method: str
    search: int
    uavs: int
    share: bool
    victims: tuple[PhoneOutcome, ...]
    found_by: tuple[int | None, ...]
    end: str
    rounds: int
    time_to_all_s: float | None
    total_path_m: float
    path_m: tuple[float, ...]
    near_misses: int
    holds: int
    wall_penetrations: int
    frames_sent: int
    frames_lost: int
    decision_ms_median: float
    cells: tuple[tuple[int, ...], ...] = field(default=(), repr=False)

    @property
    def found_all(self) -> bool:
        return all(v.outcome == "found" for v in self.victims)

    def to_json(self) -> dict[str, Any]:
        return {"method": self.method, "search": self.search, "uavs": self.uavs,
                "share": self.share, "end": self.end, "found_all": self.found_all,
                "rounds": self.rounds, "time_to_all_s": self.time_to_all_s,
                "total_path_m": self.total_path_m, "path_m": list(self.path_m),
                "near_misses": self.near_misses, "holds": self.holds,
                "wall_penetrations": self.wall_penetrations,
                "frames_sent": self.frames_sent, "frames_lost": self.frames_lost,
                "victims": [{"tx_id": v.tx_id, "victim_xy": list(v.victim_xy),
                             "outcome": v.outcome, "declared_xy": v.declared_xy,
                             "distance_m": v.distance_m, "found_by": b}
                            for v, b in zip(self.victims, self.found_by, strict=True)]}


_DRONE_STATE = ("shadow", "var", "last_xy", "prev_z", "recent", "z_best", "rising")
"""What of a phone's belief is a drone's own: the correlated-residual filter along its path
(and its last readings), while the posterior weights are the team's."""


class _SharedBeliefs:
    """The team's posteriors: a `MultiSearcher` used as the store, fed every drone's readings.

    The posterior weights of a phone are shared; the Kalman filter of the correlated residual
    (shadowing and model error, `companion.search.belief`) runs along each drone's own path:
    folding two drones' readings alternately into one filter would take readings metres apart
    for independent looks at each step and make the team overconfident."""

    def __init__(self, prototype: Any, uavs: int, rng: np.random.Generator, cell: int) -> None:
        self.multi = MultiSearcher(prototype)
        self.multi.reset(cell, 0.0, rng)
        self.state: list[dict[str, dict[str, Any]]] = [{} for _ in range(uavs)]

    def load(self, u: int) -> None:
        """Put drone `u`'s own part into every phone's belief (a fresh one where it has none)."""
        for tx_id, sub in self.multi.phones.items():
            mine = self.state[u].get(tx_id)
            core = sub.core
            if mine is None:
                mine = {"shadow": np.zeros(core.model.n_cand), "var": 0.0, "last_xy": None,
                        "prev_z": math.nan, "recent": np.full(core.params.recent, math.nan),
                        "z_best": math.nan, "rising": False}
            for k in _DRONE_STATE:
                setattr(core, k, mine[k])

    def save(self, u: int) -> None:
        for tx_id, sub in self.multi.phones.items():
            self.state[u][tx_id] = {k: getattr(sub.core, k) for k in _DRONE_STATE}

    def fold(self, u: int, obs: Observed) -> None:
        self.load(u)
        self.multi._fold(obs, obs.readings)  # a phone first heard starts with u's part fresh
        self.save(u)

    def declared_here(self, u: int, cell: int) -> str | None:
        """A phone not yet found whose stop rule holds for drone `u` at `cell`."""
        self.load(u)
        for tx_id, sub in self.multi.phones.items():
            if tx_id in self.multi.found:
                continue
            core = sub.core
            x, y = core.plan.xy[cell]
            here = mass_near(core.p, core.cand_xy, float(x), float(y), core.declare_m)
            if declares(here, core.z_best, core.threshold, core.p_arr):
                return tx_id
        return None


def _masked(sub: Any, keep: np.ndarray) -> Any:
    """A view of `sub` whose posterior is restricted to the candidates `keep` (Voronoi part);
    the whole posterior when that part holds (almost) nothing."""
    core = sub.core
    mass = float(core.p[keep].sum())
    if mass < 1e-3 or keep.all():
        return sub
    view = copy.copy(sub)
    view.core = copy.copy(core)
    view.core.logw = np.where(keep, core.logw, -800.0)
    view.core.p = np.where(keep, core.p, 0.0) / mass
    return view


def _plan_moves(beliefs: _SharedBeliefs, obs: Sequence[Observed], split: str) -> list[int]:
    """Each drone's wanted move (-1: none) from the shared posteriors and where each drone is
    (`obs`, one per drone; the module docstring)."""
    multi = beliefs.multi
    cells = [o.cell for o in obs]
    left = [i for i in multi.phones if i not in multi.found]
    u_n = len(cells)
    subs: list[Any] = []
    if not left:
        subs = [multi._scout or multi.prototype] * u_n
        groups: dict[int, list[int]] = {0: list(range(u_n))}
    else:
        cost = {(u, i): multi.phones[i].core.expected_path_m(cells[u])
                for u in range(u_n) for i in left}
        pick: dict[int, str] = {}
        if split == "assign":
            free = set(left)
            for (_c, u, i) in sorted((c, u, i) for (u, i), c in cost.items()):
                if u not in pick and i in free:
                    pick[u] = i
                    free.discard(i)
        for u in range(u_n):
            if u not in pick:
                pick[u] = min((cost[(u, i)], i) for i in left)[1]
        subs = [multi.phones[pick[u]] for u in range(u_n)]
        groups = {}
        for u in range(u_n):
            groups.setdefault(left.index(pick[u]), []).append(u)
    moves = []
    for u in range(u_n):
        beliefs.load(u)  # drone u's own residual filter, before any view of the posterior
        sub = subs[u]
        mates = next(g for g in groups.values() if u in g)
        if split == "assign" and len(mates) > 1:
            d = sub.core.model.dist_m[:, [cells[m] for m in mates]]
            sub = _masked(sub, np.argmin(d, axis=1) == mates.index(u))
        here = Observed(obs[u].cell, obs[u].heading_deg, None, obs[u].blocked)
        sub.core.locate(here)
        moves.append(int(sub.move(here)))
    return moves


def run_team_search(prototype: Any, worlds: Sequence[PhonesWorld], *, method: str,
                    search: int, search_rng: np.random.Generator,
                    world_rngs: Sequence[np.random.Generator], geometry: Any,
                    share: bool = True, split: str = "assign", patience: int = 3,
                    starts: Sequence[int] | None = None,
                    max_rounds: int | None = None) -> TeamRun:
    """Fly U = len(worlds) drones (one receiver each) against one truth (module docstring)."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r} (known: {', '.join(SPLITS)})")
    world = worlds[0]
    plan = world.plan
    u_n = len(worlds)
    max_rounds = max_rounds or len(world.ids) * plan.mission.search.max_steps
    gap = 2.0 * plan.mission.uav.radius_m
    cells = list(starts) if starts is not None else team_starts(plan, u_n)
    headings = [0.0] * u_n
    flown: list[list[int]] = [[c] for c in cells]
    path = [0.0] * u_n
    hold_s = plan.spacing_m / world.speed
    for w, r in zip(worlds, world_rngs, strict=True):
        w.start(r)
    if share:
        beliefs = _SharedBeliefs(prototype, u_n, search_rng, cells[0])
    else:
        alone = [MultiSearcher(prototype) for _ in range(u_n)]
        for s in alone:
            s.reset(cells[0], 0.0, search_rng)
        finished = [False] * u_n
    declared: dict[str, tuple[int, int, float]] = {}  # tx_id -> (cell, uav, sim s)
    t_s, near, holds, stalled = 0.0, 0, 0, [0] * u_n
    times: list[float] = []
    end = "budget"
    obs = [Observed(cells[u], 0.0, None, False,
                    worlds[u].readings(cells[u], 0.0, hold_s, world_rngs[u]))
           for u in range(u_n)]
    rounds = 0
    while rounds < max_rounds:
        t0 = time.perf_counter()
        wanted = [-1] * u_n
        if share:
            for u in range(u_n):
                beliefs.fold(u, obs[u])
                beliefs.multi.count(obs[u])
            for u in range(u_n):
                tx_id = beliefs.declared_here(u, cells[u])
                if tx_id is not None:
                    beliefs.multi.found.append(tx_id)
                    declared.setdefault(tx_id, (cells[u], u, t_s))
            if beliefs.multi.phones and all(i in beliefs.multi.found
                                            for i in beliefs.multi.phones):
                end = "final"
                break
            scout = beliefs.multi._scout  # dropped by the fold once a phone is heard
            if scout is not None:
                for u in range(u_n):
                    o = obs[u]
                    scout.core.observe(Observed(o.cell, o.heading_deg, None, o.blocked))
            wanted = _plan_moves(beliefs, obs, split)
        else:
            for u in range(u_n):
                if finished[u]:
                    continue
                c = alone[u].decide(obs[u])
                if c.kind == "found":
                    declared.setdefault(c.tx_id, (cells[u], u, t_s))
                    finished[u] = c.final
                elif c.kind == "move":
                    wanted[u] = c.action
                else:
                    finished[u] = True
            if all(finished) or all(v in declared for v in world.ids):
                end = "final"
                break
        times.append(time.perf_counter() - t0)
        # deconfliction in priority order, then fly the round together
        taken: list[tuple[Any, Any]] = []
        moves = [-1] * u_n
        walled = [False] * u_n
        for u in range(u_n):
            a = wanted[u]
            if a >= 0 and plan.next_state[cells[u], a] < 0:  # a wall: refused, as alone
                walled[u] = True
                headings[u] = 45.0 * a
                a = -1
            options = [a] if a >= 0 else []
            if a >= 0 and stalled[u] >= patience:
                options = [int(x) for x in search_rng.permutation(plan.allowed(cells[u]))]
            for cand in options:
                nxt = int(plan.next_state[cells[u], cand])
                if nxt < 0:
                    continue
                seg = (plan.xy[cells[u]], plan.xy[nxt])
                others = [(plan.xy[cells[v]], plan.xy[cells[v]]) for v in range(u + 1, u_n)]
                if all(segment_gap_m(*seg, *o) >= gap for o in taken + others):
                    moves[u] = cand
                    break
            if moves[u] < 0 and a >= 0:
                holds += 1
                stalled[u] += 1
            else:
                stalled[u] = 0
            dest = cells[u] if moves[u] < 0 else int(plan.next_state[cells[u], moves[u]])
            taken.append((plan.xy[cells[u]], plan.xy[dest]))
        for u in range(u_n):  # near misses on what is flown
            for v in range(u + 1, u_n):
                if segment_gap_m(*taken[u], *taken[v]) < gap - 1e-9:
                    near += 1
        longest = max((float(plan.step_m[m]) for m in moves if m >= 0), default=0.0)
        seconds = longest / world.speed if longest > 0 else hold_s
        t_s += seconds
        for u in range(u_n):
            a = moves[u]
            if a >= 0:
                headings[u] = 45.0 * a
                cells[u] = int(plan.next_state[cells[u], a])
                flown[u].append(cells[u])
                path[u] += float(plan.step_m[a])
            obs[u] = Observed(cells[u], headings[u], None, walled[u],
                              worlds[u].readings(cells[u], headings[u], seconds, world_rngs[u]))
        rounds += 1
    return _team_run(method, search, share, world, declared, end, rounds, path, near, holds,
                     flown, worlds, times, geometry)


def _team_run(method: str, search: int, share: bool, world: PhonesWorld,
              declared: dict[str, tuple[int, int, float]], end: str, rounds: int,
              path: list[float], near: int, holds: int, flown: list[list[int]],
              worlds: Sequence[PhonesWorld], times: list[float], geometry: Any) -> TeamRun:
    plan = world.plan
    victims = judge(world, {i: (cell, None) for i, (cell, _u, _t) in declared.items()})
    by = [declared[i][1] + 1 if i in declared else None for i in world.ids]
    all_found = all(v.outcome == "found" for v in victims)
    t_all = max(declared[i][2] for i in world.ids) if all_found else None
    return TeamRun(
        method=method, search=search, uavs=len(worlds), share=share, victims=tuple(victims),
        found_by=tuple(by), end=end, rounds=rounds, time_to_all_s=t_all,
        total_path_m=float(sum(path)), path_m=tuple(path), near_misses=near, holds=holds,
        wall_penetrations=sum(penetrations(plan, geometry, c) for c in flown),
        frames_sent=sum(w.sent for w in worlds), frames_lost=sum(w.lost for w in worlds),
        decision_ms_median=statistics.median(times) * 1e3 if times else 0.0,
        cells=tuple(tuple(c) for c in flown))


def summarise_team(runs: Sequence[TeamRun], *, budget_s: float | None = None
                   ) -> dict[str, Any]:
    """Issue 19's summary of one method: `found_all_rate`, `time_to_all_s` (median over every
    search, a search that did not find all counting as `budget_s`, or over the searches that
    did when no budget is given), `total_path_m` (median), `false_find_rate` (per victim),
    `near_misses` (total), `out_of_battery` (0: the simulated team has no battery model; the
    flown stack's `companion sil --battery-s` measures it)."""
    n = len(runs)
    victims = [v for r in runs for v in r.victims]
    times = [r.time_to_all_s for r in runs if r.time_to_all_s is not None]
    if budget_s is not None:
        times = [budget_s if r.time_to_all_s is None else r.time_to_all_s for r in runs]
    return {
        "n_searches": n,
        "uavs": runs[0].uavs if runs else 0,
        "found_all_rate": sum(r.found_all for r in runs) / n if n else 0.0,
        "victim_success_rate": (sum(v.outcome == "found" for v in victims) / len(victims)
                                if victims else 0.0),
        "false_find_rate": (sum(v.outcome == "false" for v in victims) / len(victims)
                            if victims else 0.0),
        "time_to_all_s": statistics.median(times) if times else None,
        "total_path_m": statistics.median(r.total_path_m for r in runs) if n else 0.0,
        "near_misses": sum(r.near_misses for r in runs),
        "holds": sum(r.holds for r in runs),
        "wall_penetrations": sum(r.wall_penetrations for r in runs),
        "out_of_battery": 0,
    }


def team_starts(plan: Any, uavs: int) -> list[int]:
    """Take-off cells: the mission's start, then the free cells nearest to it by path whose
    centres are at least one grid spacing (and 4 x uav.radius_m) from every other chosen one,
    so that no two drones take off closer than twice their radius."""
    start = np.zeros(plan.n_cells, dtype=bool)
    start[plan.start_cell] = True
    dist = plan.path_m(start)
    apart = max(plan.spacing_m, 4.0 * plan.mission.uav.radius_m) - 1e-9
    chosen = [int(plan.start_cell)]
    for c in np.argsort(dist, kind="stable"):
        if len(chosen) == uavs or not np.isfinite(dist[c]):
            break
        if plan.free[c] and all(np.hypot(*(plan.xy[c] - plan.xy[o])) >= apart for o in chosen):
            chosen.append(int(c))
    if len(chosen) < uavs:
        raise ValueError(f"no room for {uavs} drones to take off near the start")
    return chosen


def team_worlds(world: PhonesWorld, uavs: int) -> list[PhonesWorld]:
    """One receiver's world per drone: the same truth (shared), the frames on air each its own
    (`PhonesWorld.start` draws them per receiver)."""
    return [copy.copy(world) for _ in range(uavs)]
