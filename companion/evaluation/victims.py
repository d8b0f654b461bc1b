"""Measuring a search for a victim whose position is unknown (docs/DESIGN.md section 9).

`draw_victims` draws victim positions among the free cells from which the start is reachable
and at least `MIN_PATH_M` of path away. `run_search` flies one `Searcher` against one
`TruthWorld`: it asks the searcher for a decision after every arrival, moves on the plan's
move table (a refused move leaves the drone where it was, facing the refused direction, and is
counted as a wall block), reads the truth at the new cell and heading, and stops when the
searcher declares the victim found or gives up, or at `search.max_steps` moves. Success is
judged on the truth: declared within `found_radius_m` of the victim. A declaration anywhere
else is a false find, a search that never stops is `budget`; both count apart.

Methods: `q_policy` and `infotaxis` and `greedy` come from `companion.search.factory`
(whatever kinds it has), `cell_oracle` is the paper's cell Q-policy trained on the true
victim (`oracle.CellOracle`), `shortest` the shortest path to the nearest truly-found cell (the
lower bound: success, path = shortest).

Wall penetrations are counted from the geometry (rf_world's wall rule on every flown segment),
independently of the move table, and must be 0.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.evaluation.metrics import spl
from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.search.api import Observed, Searcher
from companion.search.levels import MIN_VICTIM_PATH_M
from companion.search.plan import KnownPlan

__all__ = ["BASELINES", "MIN_PATH_M", "PlanWalk", "SearchRun", "UnknownEvaluation", "draw_victims",
           "evaluate_unknown", "method_names", "penetrations", "run_search", "run_shortest",
           "summarise_runs", "victim_cells"]

MIN_PATH_M = MIN_VICTIM_PATH_M  # the name this module exports

BASELINES = ("cell_oracle", "shortest")


def method_names(kinds: Sequence[str]) -> tuple[str, ...]:
    """Every method for the factory's searcher `kinds`: `q` is named `q_policy`."""
    return tuple("q_policy" if k == "q" else k for k in kinds) + BASELINES


def victim_cells(plan: KnownPlan, min_path_m: float = MIN_PATH_M) -> NDArray[np.int64]:
    """The cells a victim may be drawn in: free, reachable from the start and at least
    `min_path_m` of path away (docs/DESIGN.md section 9.2)."""
    start = np.zeros(plan.n_cells, dtype=bool)
    start[plan.start_cell] = True
    dist = plan.path_m(start)
    return np.flatnonzero(plan.free & np.isfinite(dist) & (dist >= min_path_m - 1e-9))


def draw_victims(plan: KnownPlan, n: int, rng: np.random.Generator, *,
                 min_path_m: float = MIN_PATH_M) -> list[tuple[float, float]]:
    """`n` victim positions (cell centres, plan metres) among the free cells reachable from
    the start and at least `min_path_m` of path away; without repetition while there are
    enough cells. ValueError when there is none."""
    if n <= 0:
        raise ValueError(f"the number of victims must be > 0, got {n}")
    ok = victim_cells(plan, min_path_m)
    if ok.size == 0:
        raise ValueError(f"no free cell is reachable from the start and at least "
                         f"{min_path_m:g} m of path away")
    cells = rng.choice(ok, size=n, replace=n > ok.size)
    return [(float(plan.xy[c, 0]), float(plan.xy[c, 1])) for c in cells]


@dataclass(frozen=True)
class SearchRun:
    """One search for one victim by one method: every figure of docs/DESIGN.md section 9."""

    method: str
    victim: int
    victim_xy: tuple[float, float]
    start_xy: tuple[float, float]
    outcome: str
    """found, false_find, give_up, budget (never stopped), stuck (blocked too often)"""
    success: bool
    false_find: bool
    declared_xy: tuple[float, float] | None
    end_xy: tuple[float, float]
    steps: int
    path_m: float
    shortest_m: float
    ratio: float | None
    spl: float
    wall_blocks: int
    wall_penetrations: int
    decisions: int
    decision_ms_median: float
    compute_s: float
    flight_time_s: float
    reason: str = ""
    cells: tuple[int, ...] = field(default=(), repr=False)

    def to_json(self, with_path: bool = False, xy: NDArray[np.float64] | None = None
                ) -> dict[str, Any]:
        d = asdict(self)
        d.pop("cells")
        for k in ("victim_xy", "start_xy", "declared_xy", "end_xy"):
            d[k] = None if d[k] is None else list(d[k])
        if with_path and xy is not None:
            d["path_xy"] = [[float(xy[c, 0]), float(xy[c, 1])] for c in self.cells]
        return d


def penetrations(plan: KnownPlan, geometry: Any, cells: Sequence[int]) -> int:
    """Flown segments the wall rule (geometry, not the move table) does not clear."""
    if len(cells) < 2:
        return 0
    pairs = np.unique(np.column_stack([cells[:-1], cells[1:]]), axis=0)
    a, b = plan.xy[pairs[:, 0]], plan.xy[pairs[:, 1]]
    go = geometry.travel_many(a, b, plan.mission.uav.radius_m)
    bad = {(int(p), int(q)) for (p, q), g, length in
           zip(pairs, go, np.linalg.norm(b - a, axis=1), strict=True) if g < length - 1e-9}
    return sum((int(p), int(q)) in bad for p, q in zip(cells[:-1], cells[1:], strict=True))


def _run(method: str, victim: int, truth: TruthWorld, cells: list[int], *, outcome: str,
         declared: int | None, path_m: float, blocks: int, times: list[float],
         geometry: Any, reason: str = "") -> SearchRun:
    plan = truth.plan
    start = cells[0]
    success = outcome == "found"
    shortest = float(truth.shortest_m[start])
    return SearchRun(
        method=method, victim=victim, victim_xy=truth.victim_xy,
        start_xy=(float(plan.xy[start, 0]), float(plan.xy[start, 1])), outcome=outcome,
        success=success, false_find=outcome == "false_find",
        declared_xy=None if declared is None else (float(plan.xy[declared, 0]),
                                                   float(plan.xy[declared, 1])),
        end_xy=(float(plan.xy[cells[-1], 0]), float(plan.xy[cells[-1], 1])),
        steps=len(cells) - 1, path_m=path_m, shortest_m=shortest,
        ratio=path_m / shortest if success and shortest > 0 else None,
        spl=spl(success, shortest, path_m), wall_blocks=blocks,
        wall_penetrations=penetrations(plan, geometry, cells), decisions=len(times),
        decision_ms_median=statistics.median(times) * 1e3 if times else 0.0,
        compute_s=float(sum(times)), flight_time_s=path_m / plan.mission.uav.speed_mps,
        reason=reason, cells=tuple(cells))


@dataclass
class PlanWalk:
    """The drone on the plan's move table in one evaluated search: the cells it reached (the
    start first), the moves the plan refused, the path flown (m)."""

    plan: KnownPlan
    cells: list[int]
    blocks: int = 0
    path_m: float = 0.0

    @property
    def cell(self) -> int:
        return self.cells[-1]

    @property
    def steps(self) -> int:
        return len(self.cells) - 1

    def move(self, action: int) -> bool:
        """Fly `action`; True when the plan refuses it (a wall block: the drone stays)."""
        nxt = int(self.plan.next_state[self.cell, action])
        if nxt < 0:
            self.blocks += 1
            return True
        self.cells.append(nxt)
        self.path_m += float(self.plan.step_m[action])
        return False


def run_search(searcher: Searcher, truth: TruthWorld, *, method: str, victim: int,
               search_rng: np.random.Generator, world_rng: np.random.Generator,
               geometry: Any, max_steps: int | None = None,
               start_heading_deg: float = 0.0) -> SearchRun:
    """Fly `searcher` from the plan's start against `truth` (see the module docstring).

    `search_rng` goes to the searcher, `world_rng` draws the readings' fading and noise.
    Moves the plan refuses are not steps; more than `max_steps` of them in one search end it
    as `stuck`."""
    plan = truth.plan
    max_steps = max_steps or plan.mission.search.max_steps
    heading = float(start_heading_deg)
    walk = PlanWalk(plan, [plan.start_cell])
    searcher.reset(walk.cell, heading, search_rng)
    obs = Observed(walk.cell, heading, truth.reading(walk.cell, heading, world_rng), False)
    times: list[float] = []
    outcome, declared, reason = "budget", None, ""
    while walk.steps < max_steps:
        t0 = time.perf_counter()
        choice = searcher.decide(obs)
        times.append(time.perf_counter() - t0)
        if choice.kind == "found":
            declared = walk.cell
            outcome = "found" if truth.true_found[walk.cell] else "false_find"
            reason = choice.reason
            break
        if choice.kind == "give_up":
            outcome, reason = "give_up", choice.reason
            break
        heading = 45.0 * choice.action
        blocked = walk.move(choice.action)
        if blocked and walk.blocks > max_steps:
            outcome, reason = "stuck", f"{walk.blocks} wall blocks"
            break
        obs = Observed(walk.cell, heading, truth.reading(walk.cell, heading, world_rng),
                       blocked)
    return _run(method, victim, truth, walk.cells, outcome=outcome, declared=declared,
                path_m=walk.path_m, blocks=walk.blocks, times=times, geometry=geometry,
                reason=reason)


def run_shortest(truth: TruthWorld, *, victim: int, geometry: Any) -> SearchRun:
    """The lower bound: the shortest allowed path to the nearest truly-found cell."""
    plan = truth.plan
    dist = truth.shortest_m
    cell = plan.start_cell
    if not np.isfinite(dist[cell]):
        return _run("shortest", victim, truth, [cell], outcome="give_up", declared=None,
                    path_m=0.0, blocks=0, times=[], geometry=geometry,
                    reason="no truly-found cell is reachable")
    cells, path = [cell], float(dist[cell])  # the walk's length, without rounding apart
    while dist[cell] > 0:
        _d, _a, nxt = min((dist[t] + plan.step_m[a], a, int(t))
                          for a, t in enumerate(plan.next_state[cell]) if t >= 0)
        cells.append(nxt)
        cell = nxt
    return _run("shortest", victim, truth, cells, outcome="found", declared=cell,
                path_m=path, blocks=0, times=[], geometry=geometry)


def summarise_runs(runs: Sequence[SearchRun]) -> dict[str, Any]:
    """The summary of one method (docs/DESIGN.md sections 9 and 10). `median_steps` is over every
    search; `mean_ratio` over the successes; rates over every search. With one victim per
    search issue 18's keys are today's figures under their K-victim names."""
    n = len(runs)
    ok = [r for r in runs if r.success]
    ratios = [r.ratio for r in ok if r.ratio is not None]
    decision = [r.decision_ms_median for r in runs if r.decisions]

    def rate(pred: Callable[[SearchRun], bool]) -> float:
        return sum(pred(r) for r in runs) / n if n else 0.0

    return {
        "n_searches": n,
        "success_rate": rate(lambda r: r.success),
        "false_find_rate": rate(lambda r: r.false_find),
        "no_stop_rate": rate(lambda r: r.outcome in ("budget", "stuck")),
        "give_up_rate": rate(lambda r: r.outcome == "give_up"),
        "spl": sum(r.spl for r in runs) / n if n else 0.0,
        "mean_ratio": sum(ratios) / len(ratios) if ratios else None,
        "median_steps": statistics.median(r.steps for r in runs) if n else 0.0,
        "median_path_m": statistics.median(r.path_m for r in runs) if n else 0.0,
        "wall_blocks": sum(r.wall_blocks for r in runs),
        "wall_penetrations": sum(r.wall_penetrations for r in runs),
        "median_decision_ms": statistics.median(decision) if decision else 0.0,
        "compute_s": sum(r.compute_s for r in runs),
        # issue 18's keys, the same figures for one victim per search (K = 1): found all is
        # found, the tour is the shortest path, one phone read every pose loses no frame
        "found_all_rate": rate(lambda r: r.success),
        "victim_success_rate": rate(lambda r: r.success),
        "tour_ratio": sum(ratios) / len(ratios) if ratios else None,
        "frames_lost_rate": 0.0,
    }


@dataclass(frozen=True, eq=False)
class UnknownEvaluation:
    """Every method's searches for every victim, and what they were judged in."""

    mission: Any
    plan: KnownPlan
    victims: list[tuple[float, float]]
    methods: tuple[str, ...]
    runs: dict[str, list[SearchRun]]
    draw: WorldDraw
    seed: int
    world_seed: int
    engine: str
    threshold_dbm: float
    notes: dict[str, Any]

    def summaries(self) -> dict[str, dict[str, Any]]:
        return {m: summarise_runs(self.runs[m]) for m in self.methods}

    def to_json(self, with_paths: bool = False) -> dict[str, Any]:
        """docs/DESIGN.md section 9: a `summary` (the first method's) on top, every method's summary
        and per-victim rows under `methods`."""
        s = self.summaries()
        main = self.methods[0]
        m = self.mission
        return {
            "mission": {"name": m.name, "sha256": m.sha256},
            "victims": [list(v) for v in self.victims],
            "seed": self.seed, "world_seed": self.world_seed, "engine": self.engine,
            "world": self.draw.to_json(), "threshold_dbm": self.threshold_dbm,
            "success_rule": "declared found within search.found_radius_m (horizontal) of the "
                            "victim; declared elsewhere: false find",
            "shortest_rule": "8-connected grid, diagonal sqrt(2) x spacing, no corner "
                             "cutting, to the nearest free cell within found_radius_m",
            "summary": {"method": main, **s[main]},
            "methods": {k: {"summary": s[k],
                            "per_victim": [r.to_json(with_paths, self.plan.xy)
                                           for r in self.runs[k]]} for k in self.methods},
            "notes": self.notes,
        }


def evaluate_unknown(mission: Any, victims: Sequence[tuple[float, float]], *,
                     searchers: dict[str, Callable[[], Searcher]], methods: Sequence[str],
                     seed: int, world_seed: int, draw: WorldDraw, engine: str = "fast",
                     engine_settings: Any = None, plan: KnownPlan | None = None,
                     oracle_episodes: int | None = None,
                     progress: Callable[[int], None] | None = None,
                     drift: Any = None) -> UnknownEvaluation:
    """Fly every method for every victim. Victim k's world is seeded by (world_seed, k): its
    shadowing field from that seed, its readings from (world_seed, k, 1), the same stream for
    every method; the searcher's generator from (seed, k). `drift`: an `evaluation.drift.Drift`
    flies them on a drifting position estimate."""
    from companion.evaluation.oracle import DEFAULT_EPISODES, OracleTrainer
    from rf_world.geometry import FloorPlanGeometry

    plan = plan or KnownPlan.of(mission)
    geometry = FloorPlanGeometry(mission.floorplan)
    trainer = OracleTrainer(episodes=oracle_episodes or DEFAULT_EPISODES)
    runs: dict[str, list[SearchRun]] = {m: [] for m in methods}
    threshold = float("nan")
    unreachable: list[int] = []
    for k, v in enumerate(victims):
        truth = TruthWorld(mission=mission, victim_xy=v, world_seed=(world_seed, k),
                           engine=engine, draw=draw, engine_settings=engine_settings, plan=plan)
        threshold = truth.threshold_dbm
        if not truth.truth_map().found.any():
            unreachable.append(k)
        for method in methods:
            if method == "shortest":
                runs[method].append(run_shortest(truth, victim=k, geometry=geometry))
                continue
            searcher = trainer.searcher(truth) if method == "cell_oracle" \
                else searchers[method]()
            fly = run_search if drift is None else drift.run_search  # evaluation/drift.py
            runs[method].append(fly(
                searcher, truth, method=method, victim=k,
                search_rng=np.random.default_rng((seed, k)),
                world_rng=np.random.default_rng((world_seed, k, 1)), geometry=geometry))
        if progress is not None:
            progress(1)
    notes: dict[str, Any] = {
        "victims_without_threshold_cell": unreachable,
        "victims_without_threshold_cell_doc": "victims (indices) whose world has no free cell "
        "whose local mean reaches the found threshold at any heading: a reading-threshold "
        "stop can only fire there by fading or noise"}
    if "cell_oracle" in methods:
        notes["cell_oracle"] = trainer.describe()
    return UnknownEvaluation(mission=mission, plan=plan, victims=list(victims),
                             methods=tuple(methods), runs=runs, draw=draw, seed=seed,
                             world_seed=world_seed, engine=engine, threshold_dbm=threshold,
                             notes=notes)
