"""Measuring a search for several victims at once (issue 18): every phone, one drone.

`draw_victim_sets` draws N searches of K victims each by docs/DESIGN.md section 9's rule (free
cells reachable from the start, at least `MIN_PATH_M` of path away), the victims of one search
at least `MIN_APART_M` apart. `PhonesWorld` is the truth of one search: one `TruthWorld` per
victim (its mean map and its own shadowing field, seeded (world_seed, search, victim)), and the
frames on air between them (`rf_world.frames`, the model `rf-world serve` runs): each step of
the drone lasts its flight time at `uav.speed_mps` (a grid spacing for a step without a move),
every phone's frames that end in it are decided against the others' (`interference=False`
puts each phone on a carrier of its own: nothing collides), and the drone's reading of a phone
is the last of its frames decoded in the step, None when none was.

`run_phones_search` flies a `MultiSearcher` (or any searcher whose `found` carries a `tx_id`):
a declaration is judged on the truth of the phone it names (within `found_radius_m` of that
victim: found; elsewhere: a false find of that victim, which is not searched again); the
search ends at the searcher's final declaration, a give-up, or K x `search.max_steps` moves
(the mission's budget is one victim's).
`cell_oracle` knows every position: the paper's cell policy trained on each true victim, flown
to each in the order of the shortest tour; `shortest` is that tour itself (`tour.py`).
With K = 1 the evaluation is `victims.evaluate_unknown`'s, unchanged (`evaluate_phones` says so).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.evaluation.tour import shortest_tour_m
from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.evaluation.victims import MIN_PATH_M, PlanWalk, penetrations, victim_cells
from companion.search.api import Observed, Searcher
from companion.search.plan import KnownPlan

__all__ = ["MIN_APART_M", "PhoneOutcome", "PhonesRun", "PhonesWorld", "draw_victim_sets",
           "judge", "phone_ids", "run_phones_search", "summarise_phones"]

MIN_APART_M = 5.0


def phone_ids(k: int) -> tuple[str, ...]:
    """The ids victims without one get: phone-1, phone-2, ... (rf-world serve's)."""
    return tuple(f"phone-{i + 1}" for i in range(k))


def draw_victim_sets(plan: KnownPlan, n: int, k: int, rng: np.random.Generator, *,
                     min_path_m: float = MIN_PATH_M, min_apart_m: float = MIN_APART_M,
                     tries: int = 200) -> list[list[tuple[float, float]]]:
    """`n` searches of `k` victims (cell centres, plan metres); ValueError when the plan has
    no room for `k` victims `min_apart_m` apart."""
    if n <= 0 or k <= 0:
        raise ValueError(f"searches and victims per search must be > 0, got {n} and {k}")
    ok = victim_cells(plan, min_path_m)
    if ok.size < k:
        raise ValueError(f"only {ok.size} free cells are reachable and at least "
                         f"{min_path_m:g} m of path from the start; {k} victims asked for")
    sets = []
    for _ in range(n):
        for _try in range(tries):
            cells = rng.choice(ok, size=k, replace=False)
            xy = plan.xy[cells]
            gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
            if k == 1 or gaps[np.triu_indices(k, 1)].min() >= min_apart_m - 1e-9:
                break
        else:
            raise ValueError(f"could not place {k} victims at least {min_apart_m:g} m apart "
                             f"in {tries} draws")
        sets.append([(float(x), float(y)) for x, y in xy])
    return sets


class PhonesWorld:
    """The truth of one search for several phones (module docstring)."""

    def __init__(self, *, mission: Any, victims: Sequence[tuple[float, float]],
                 world_seed: tuple[int, ...], draw: WorldDraw, plan: KnownPlan,
                 engine: str = "fast", engine_settings: Any = None,
                 interference: bool = True) -> None:
        from rf_world.frames import AirParams, Phone
        from rf_world.mission import DEFAULT_TRAFFIC

        self.plan = plan
        self.ids = phone_ids(len(victims))
        self.truths = [TruthWorld(mission=mission, victim_xy=v, world_seed=(*world_seed, j),
                                  engine=engine, draw=draw, engine_settings=engine_settings,
                                  plan=plan) for j, v in enumerate(victims)]
        carrier = float(mission.victim.frequency_hz)
        self.phones = tuple(
            Phone(id=i, channel_hz=carrier if interference else carrier + 1e6 * j,
                  frames_per_s=DEFAULT_TRAFFIC.frames_per_s, airtime_s=DEFAULT_TRAFFIC.airtime_s)
            for j, i in enumerate(self.ids))
        sens = mission.uav.receiver.sensitivity_dbm
        self.air_params = AirParams(noise_dbm=sens - 10.0, fading=draw.fading,
                                    rician_k_db=draw.rician_k_db,
                                    measurement_noise_db=draw.noise_db)
        self.speed = float(mission.uav.speed_mps)
        self.sent = 0
        self.lost = 0

    def start(self, rng: np.random.Generator) -> None:
        from rf_world.frames import start_air

        self.t_s = 0.0
        self.sent = self.lost = 0
        self._air = start_air(self.phones, 0.0, rng)

    def readings(self, cell: int, heading_deg: float, seconds: float,
                 rng: np.random.Generator) -> tuple[tuple[str, float | None], ...]:
        """The step of `seconds` ending at `cell`, `heading_deg`: per phone, its reading."""
        from rf_world.frames import advance

        mean = [float(np.nan_to_num(t.local_mean_dbm[t.layer(heading_deg), cell], nan=-400.0,
                                    neginf=-400.0)) for t in self.truths]
        self.t_s += seconds
        self._air, step = advance(self._air, self.phones, self.t_s, mean, rng, self.air_params)
        self.sent += int(step.sent.sum())
        self.lost += int(step.collided.sum())
        return tuple(step.readings().items())


@dataclass(frozen=True)
class PhoneOutcome:
    """One victim of a search: found, false (declared elsewhere) or missed."""

    tx_id: str
    victim_xy: tuple[float, float]
    outcome: str
    declared_xy: tuple[float, float] | None
    distance_m: float | None
    step: int | None


@dataclass(frozen=True)
class PhonesRun:
    """One search for several victims by one method."""

    method: str
    search: int
    victims: tuple[PhoneOutcome, ...]
    end: str
    """final (the searcher's last declaration), give_up, budget, stuck"""
    steps: int
    path_m: float
    tour_m: float
    wall_blocks: int
    wall_penetrations: int
    frames_sent: int
    frames_lost: int
    decisions: int
    decision_ms_median: float
    reason: str = ""
    cells: tuple[int, ...] = field(default=(), repr=False)

    @property
    def found_all(self) -> bool:
        return all(v.outcome == "found" for v in self.victims)

    @property
    def false_finds(self) -> int:
        return sum(v.outcome == "false" for v in self.victims)

    @property
    def tour_ratio(self) -> float | None:
        return self.path_m / self.tour_m if self.found_all and self.tour_m > 0 else None

    def to_json(self, xy: Any = None) -> dict[str, Any]:
        return {
            "method": self.method, "search": self.search, "end": self.end,
            "found_all": self.found_all, "steps": self.steps, "path_m": self.path_m,
            "tour_m": self.tour_m, "tour_ratio": self.tour_ratio,
            "wall_blocks": self.wall_blocks, "wall_penetrations": self.wall_penetrations,
            "frames_sent": self.frames_sent, "frames_lost": self.frames_lost,
            "decisions": self.decisions, "decision_ms_median": self.decision_ms_median,
            "reason": self.reason,
            "victims": [{"tx_id": v.tx_id, "victim_xy": list(v.victim_xy),
                         "outcome": v.outcome,
                         "declared_xy": None if v.declared_xy is None else list(v.declared_xy),
                         "distance_m": v.distance_m, "step": v.step} for v in self.victims],
            **({"path_xy": [[float(xy[c, 0]), float(xy[c, 1])] for c in self.cells]}
               if xy is not None else {})}


def judge(world: PhonesWorld, declared: dict[str, tuple[int, int | None]]
          ) -> tuple[PhoneOutcome, ...]:
    """Every victim of `world` judged on the truth by the declaration of its id (tx_id ->
    (cell, step)): found within the found radius, false elsewhere, missed when undeclared."""
    plan = world.plan
    out = []
    for tx_id, truth in zip(world.ids, world.truths, strict=True):
        if tx_id not in declared:
            out.append(PhoneOutcome(tx_id, truth.victim_xy, "missed", None, None, None))
            continue
        cell, step = declared[tx_id]
        xy = (float(plan.xy[cell, 0]), float(plan.xy[cell, 1]))
        d = float(np.hypot(xy[0] - truth.victim_xy[0], xy[1] - truth.victim_xy[1]))
        out.append(PhoneOutcome(tx_id, truth.victim_xy,
                                "found" if truth.true_found[cell] else "false", xy, d, step))
    return tuple(out)


def tour_of(world: PhonesWorld) -> Any:
    """The shortest tour from the start through every victim's found disc."""
    return shortest_tour_m(world.plan, world.plan.start_cell,
                           [t.true_found for t in world.truths])


def run_phones_search(searcher: Searcher, world: PhonesWorld, *, method: str, search: int,
                      search_rng: np.random.Generator, world_rng: np.random.Generator,
                      geometry: Any, tour_m: float, max_steps: int | None = None) -> PhonesRun:
    """Fly `searcher` from the plan's start against `world` (the module docstring)."""
    plan = world.plan
    max_steps = max_steps or len(world.ids) * plan.mission.search.max_steps
    hold_s = plan.spacing_m / world.speed
    heading = 0.0
    walk = PlanWalk(plan, [plan.start_cell])
    searcher.reset(walk.cell, heading, search_rng)
    world.start(world_rng)
    obs = Observed(walk.cell, heading, None, False,
                   world.readings(walk.cell, heading, hold_s, world_rng))
    declared: dict[str, tuple[int, int | None]] = {}
    times: list[float] = []
    end, reason = "budget", ""
    while walk.steps < max_steps:
        t0 = time.perf_counter()
        choice = searcher.decide(obs)
        times.append(time.perf_counter() - t0)
        seconds = hold_s
        blocked = False
        if choice.kind == "found":
            declared.setdefault(choice.tx_id, (walk.cell, walk.steps))
            if choice.final:
                end, reason = "final", choice.reason
                break
        elif choice.kind == "give_up":
            end, reason = "give_up", choice.reason
            break
        else:
            heading = 45.0 * choice.action
            blocked = walk.move(choice.action)
            if blocked and walk.blocks > max_steps:
                end, reason = "stuck", f"{walk.blocks} wall blocks"
                break
            if not blocked:
                seconds = float(plan.step_m[choice.action]) / world.speed
        obs = Observed(walk.cell, heading, None, blocked,
                       world.readings(walk.cell, heading, seconds, world_rng))
    return PhonesRun(
        method=method, search=search, victims=judge(world, declared), end=end,
        steps=walk.steps, path_m=walk.path_m, tour_m=tour_m, wall_blocks=walk.blocks,
        wall_penetrations=penetrations(plan, geometry, walk.cells), frames_sent=world.sent,
        frames_lost=world.lost, decisions=len(times),
        decision_ms_median=statistics.median(times) * 1e3 if times else 0.0, reason=reason,
        cells=tuple(walk.cells))


def summarise_phones(runs: Sequence[PhonesRun]) -> dict[str, Any]:
    """Issue 18's summary of one method: rates per search (`found_all_rate`) and per victim
    (`victim_success_rate`, `false_find_rate`), the tour ratio over the searches that found
    every victim (mean and median), the share of frames lost to collisions."""
    n = len(runs)
    victims = [v for r in runs for v in r.victims]
    ratios = [r.tour_ratio for r in runs if r.tour_ratio is not None]
    sent = sum(r.frames_sent for r in runs)
    decision = [r.decision_ms_median for r in runs if r.decisions]
    return {
        "n_searches": n,
        "n_victims": len(victims),
        "found_all_rate": sum(r.found_all for r in runs) / n if n else 0.0,
        "victim_success_rate": (sum(v.outcome == "found" for v in victims) / len(victims)
                                if victims else 0.0),
        "false_find_rate": (sum(v.outcome == "false" for v in victims) / len(victims)
                            if victims else 0.0),
        "missed_rate": (sum(v.outcome == "missed" for v in victims) / len(victims)
                        if victims else 0.0),
        "tour_ratio": sum(ratios) / len(ratios) if ratios else None,
        "median_tour_ratio": statistics.median(ratios) if ratios else None,
        "median_steps": statistics.median(r.steps for r in runs) if n else 0.0,
        "median_path_m": statistics.median(r.path_m for r in runs) if n else 0.0,
        "frames_lost_rate": sum(r.frames_lost for r in runs) / sent if sent else 0.0,
        "wall_blocks": sum(r.wall_blocks for r in runs),
        "wall_penetrations": sum(r.wall_penetrations for r in runs),
        "median_decision_ms": statistics.median(decision) if decision else 0.0,
    }
