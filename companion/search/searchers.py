"""Searchers over a belief: the Q-policy trained over random victims, and infotaxis.

Both keep the posterior of `companion.search.belief` over the plan model's candidates, and both
stop by the same rule: the victim is declared found when the posterior mass within the found
radius of the drone reaches `p_stop`. They differ in how they move:

- `QSearcher` reads its state from the belief (`companion.search.features`) and takes the
  greedy action of a Q-table trained by `companion.search.training` (the same numba functions);
- `DescentSearcher` follows the `descent` encoder's direction itself, without a learned
  table: the allowed move whose cell has the least posterior-expected path distance to the
  victim, plus a revisit penalty (metres per earlier visit) so that it does not pace where the
  belief is flat; the baseline that shows what the Q-table adds or costs;
- `InfotaxisSearcher` takes the move whose expected reading leaves the least posterior entropy
  (Vergassola et al. 2007), sampled from the belief's own predictive distribution; with
  `space_aware` it minimises log2(expected distance + 2^(H - 1)) instead (Loisy and Eloy 2022),
  which keeps it from dithering where the entropy is flat.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from companion.search.api import Choice, Observed
from companion.search.belief import (
    BeliefParams,
    belief_update,
    mass_near,
    neighbour_table,
    normalise,
)
from companion.search.features import (
    declares,
    descent_costs,
    encode_reactive,
    locate_step,
    observe_step,
    push_reading,
)
from companion.search.kernel import choose
from companion.search.model import STEP_DB, PlanModel
from companion.search.plan import KnownPlan

__all__ = ["BeliefCore", "DescentSearcher", "InfotaxisSearcher", "QSearcher"]


class BeliefCore:
    """The posterior of one search and the bookkeeping around it."""

    def __init__(self, *, plan: KnownPlan, model: PlanModel, params: BeliefParams,
                 sensitivity_dbm: float, threshold_dbm: float, descent: bool = False) -> None:
        self.plan = plan
        self.descent = descent
        self.threshold = threshold_dbm
        self.model = model
        self.params = params
        self.p_arr = params.as_array()
        if params.here_m is None:
            self.p_arr[6] = plan.mission.search.found_radius_m
        self.sens = sensitivity_dbm
        self.radius = plan.mission.search.found_radius_m
        # Declare on the mass close to the drone, so that a find at the disc's edge is rare.
        self.declare_m = (params.declare_m if params.declare_m is not None else
                          0.75 * self.radius)
        self.cand_xy = np.ascontiguousarray(plan.xy[model.cand])
        self.nbr = neighbour_table(self.cand_xy, self.radius)
        self.step_m = np.ascontiguousarray(plan.step_m)
        self.next_state = np.ascontiguousarray(plan.next_state)
        self.reset()

    def reset(self) -> None:
        v = self.model.n_cand
        self.logw = np.zeros(v)
        self.shadow = np.zeros(v)
        self.p = np.full(v, 1.0 / v)
        self.var = 0.0
        self.last_xy: NDArray[np.float64] | None = None
        self.prev_z = math.nan
        self.recent = np.full(self.params.recent, math.nan)
        self.z_best = math.nan
        self.rising = False
        self.target = -1
        self.here = 0.0
        self.state = 0

    def heading_index(self, heading_deg: float) -> int:
        return int(round(heading_deg / 45.0)) % 8 % self.model.n_headings

    def rho_to(self, cell: int) -> float:
        if self.last_xy is None:
            return 0.0
        d = float(np.hypot(*(self.plan.xy[cell] - self.last_xy)))
        return math.exp(-d / self.params.corr_m)

    def observe(self, obs: Observed) -> None:
        z = math.nan if obs.rss_dbm is None else float(obs.rss_dbm)
        level = self.sens if math.isnan(z) else z
        prev = self.sens if math.isnan(self.prev_z) else self.prev_z
        rising = level > prev
        x, y = self.plan.xy[obs.cell]
        row = self.model.pred_u8[obs.cell, self.heading_index(obs.heading_deg)]
        self.var, self.here, self.target, self.state = observe_step(
            self.logw, self.shadow, self.var, self.p, row, self.model.floor_dbm, STEP_DB,
            self.model.bias_db, z, self.rho_to(obs.cell), self.sens, self.p_arr, self.cand_xy,
            self.nbr, float(x), float(y), self.radius, self.declare_m, self.target, self.next_state,
            self.step_m, self.model.dist_m, obs.cell, rising, obs.blocked, self.descent)
        self.last_xy = self.plan.xy[obs.cell].copy()
        self.prev_z = z
        self.z_best = push_reading(self.recent, z)
        self.rising = rising

    def locate(self, obs: Observed) -> None:
        """The drone is at `obs.cell` and this phone was not heard there (one of several, its
        frames lost or none sent): no evidence, only the view from the new place."""
        x, y = self.plan.xy[obs.cell]
        self.here, self.target, self.state = locate_step(
            self.logw, self.p, self.p_arr, self.cand_xy, self.nbr, float(x), float(y),
            self.declare_m, self.target, self.next_state, self.step_m, self.model.dist_m,
            obs.cell, self.rising, obs.blocked, self.descent)

    def expected_path_m(self, cell: int) -> float:
        """The posterior-expected path distance from `cell` to this phone (m; cells cut off
        from `cell` count as 10 km)."""
        return float(self.p @ np.minimum(self.model.dist_m[:, cell], 1e4))

    @property
    def declares(self) -> bool:
        return declares(self.here, self.z_best, self.threshold, self.p_arr)

    def found_choice(self) -> Choice:
        return Choice("found", reason=f"posterior mass {self.here:.2f} within "
                                      f"{self.declare_m:g} m")


class _CountingSearcher:
    """A belief searcher that counts its visits per cell and moves by `move` (one decision:
    fold the reading in, declare by the stop rule, else move). `count`, `core` and `move` are
    also what `companion.search.multi.MultiSearcher` drives, one such searcher per phone."""

    core: BeliefCore

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self.core.reset()
        self.decision_s: list[float] = []
        self.visits = np.zeros(self.core.plan.n_cells, dtype=np.int64)

    def count(self, obs: Observed) -> None:
        """One more visit of the cell the drone is in (or, after a wall, of the refused one)."""
        if not obs.blocked:
            self.visits[obs.cell] += 1
        else:  # a wall the plan does not have stopped the move (a drifting estimate, issue 17)
            refused = int(self.core.plan.next_state[obs.cell,
                                                    int(round(obs.heading_deg / 45.0)) % 8])
            if refused >= 0:  # counted as a visit: the tabu turns the searcher elsewhere
                self.visits[refused] += 1

    def decide(self, obs: Observed) -> Choice:
        t0 = time.perf_counter()
        core = self.core
        self.count(obs)
        core.observe(obs)
        if core.declares:
            choice = core.found_choice()
        else:
            a = self.move(obs)
            choice = (Choice("move", a) if a >= 0 else
                      Choice("give_up", reason="no move allowed from this cell"))
        self.decision_s.append(time.perf_counter() - t0)
        return choice

    def move(self, obs: Observed) -> int:
        raise NotImplementedError


class QSearcher(_CountingSearcher):
    """The Q-policy over the belief (or reactive) state: a `Searcher`."""

    def __init__(self, *, plan: KnownPlan, model: PlanModel, q: NDArray[np.floating],
                 encoder: str, params: BeliefParams, sensitivity_dbm: float,
                 threshold_dbm: float, tabu: float = 0.5) -> None:
        self.name = f"q_{encoder}"
        self.tabu = tabu
        self.core = BeliefCore(plan=plan, model=model, params=params,
                               sensitivity_dbm=sensitivity_dbm, threshold_dbm=threshold_dbm,
                               descent=encoder == "descent")
        self.q = np.asarray(q, dtype=np.float64)
        self.encoder = encoder
        self.threshold = threshold_dbm
        self.decision_s = []

    def move(self, obs: Observed) -> int:
        core = self.core
        state = core.state
        if self.encoder == "reactive":
            z = math.nan if obs.rss_dbm is None else obs.rss_dbm
            state = encode_reactive(z, self.threshold, core.rising,
                                    core.heading_index(obs.heading_deg), obs.blocked)
        return int(choose(self.q, state, core.next_state, obs.cell, self.visits, self.tabu))


class DescentSearcher(_CountingSearcher):
    """Descent of the posterior-expected path distance (a `Searcher`; module docstring)."""

    def __init__(self, *, plan: KnownPlan, model: PlanModel, params: BeliefParams,
                 sensitivity_dbm: float, threshold_dbm: float, tabu_m: float = 0.5) -> None:
        self.name = "descent"
        self.tabu_m = tabu_m
        self.core = BeliefCore(plan=plan, model=model, params=params,
                               sensitivity_dbm=sensitivity_dbm, threshold_dbm=threshold_dbm)
        self._cost = np.empty(9)
        self.decision_s = []

    def move(self, obs: Observed) -> int:
        core = self.core
        descent_costs(core.logw, core.params.beta, core.model.dist_m, core.next_state,
                      obs.cell, self._cost)
        # the least cost plus tabu_m per earlier visit: the kernel's greedy choice on -cost
        return int(choose(-self._cost[None, :8], 0, core.next_state, obs.cell, self.visits,
                          self.tabu_m))


class InfotaxisSearcher:
    """Infotaxis on the belief (a `Searcher`): the most informative next move."""

    def __init__(self, *, plan: KnownPlan, model: PlanModel, params: BeliefParams,
                 sensitivity_dbm: float, threshold_dbm: float, space_aware: bool = True,
                 samples: int = 8) -> None:
        self.name = "sa_infotaxis" if space_aware else "infotaxis"
        self.core = BeliefCore(plan=plan, model=model, params=params,
                               sensitivity_dbm=sensitivity_dbm, threshold_dbm=threshold_dbm)
        self.space_aware = space_aware
        self.samples = samples
        self._rng = np.random.default_rng(0)
        self.decision_s: list[float] = []

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self.core.reset()
        self._rng = rng
        self.decision_s = []

    def count(self, obs: Observed) -> None:
        """Infotaxis keeps no visit counts (`MultiSearcher` calls this on every searcher)."""

    def decide(self, obs: Observed) -> Choice:
        t0 = time.perf_counter()
        core = self.core
        core.observe(obs)
        if core.declares:
            choice = core.found_choice()
        else:
            a = self.move(obs)
            choice = (Choice("move", a) if a >= 0 else
                      Choice("give_up", reason="no move allowed from this cell"))
        self.decision_s.append(time.perf_counter() - t0)
        return choice

    def move(self, obs: Observed) -> int:
        """The allowed move of the least objective (-1 when none is allowed)."""
        allowed = self.core.plan.allowed(obs.cell)
        if not allowed:
            return -1
        h_now = _entropy_bits(self.core.p)
        scores = [self._score(obs.cell, a, h_now) for a in allowed]
        return int(allowed[int(np.argmin(scores))])

    def _score(self, cell: int, action: int, h_now: float) -> float:
        """The move's objective (lower is better); `h_now` the posterior's entropy (bits)."""
        core = self.core
        target = int(core.plan.next_state[cell, action])
        row = core.model.pred_u8[target, action % core.model.n_headings]
        rho = core.rho_to(target)
        p = core.p
        picks = self._rng.choice(len(p), size=self.samples, p=p)
        s2 = core.params.shadow_db ** 2
        var = rho * rho * core.var + s2 * (1 - rho * rho)
        sd = math.sqrt(var + core.params.fast_db ** 2)
        mu = (core.model.floor_dbm + row[picks].astype(float) * STEP_DB + core.model.bias_db
              + rho * core.shadow[picks])
        zs = mu + sd * self._rng.standard_normal(self.samples)
        after = 0.0
        for z in zs:
            logw = core.logw.copy()
            shadow = core.shadow.copy()
            zz = math.nan if z < core.sens else float(z)
            belief_update(logw, shadow, core.var, row, core.model.floor_dbm, STEP_DB,
                          core.model.bias_db, zz, rho, core.sens, core.p_arr)
            q = np.empty_like(p)
            normalise(logw, q)
            after += _entropy_bits(q)
        after /= self.samples
        if not self.space_aware:
            x, y = core.plan.xy[target]
            p_find = mass_near(p, core.cand_xy, float(x), float(y), core.radius)
            return p_find * (-h_now) + (1 - p_find) * (after - h_now)
        d = np.minimum(core.model.dist_m[:, target], 1e4) / core.plan.spacing_m
        return math.log2(float(p @ d) + 2.0 ** (after - 1.0))


def _entropy_bits(p: NDArray[np.float64]) -> float:
    nz = p[p > 0]
    return float(-(nz * np.log2(nz)).sum())
