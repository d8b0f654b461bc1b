"""Several phones, one search (issue 18): a belief per transmitter id heard, one drone.

`MultiSearcher` wraps a belief searcher of `companion.search.searchers` (the Q-policy, descent,
infotaxis) and keeps one copy of it per phone: the same plan model and learned table, a
posterior of its own. Per decision (`Observed.readings`, docs/DESIGN.md section 5's `tx_id`):

- every phone's reading goes into its own posterior: a phone's readings say nothing about
  another's position (interference only decides which frames are decoded, `rf_world.frames`);
  a phone not heard in this step gets no evidence, only the view from the drone's new place
  (`BeliefCore.locate`); an id first heard starts a new posterior (uniform over the plan's
  candidates), so the drone keeps listening for phones it has not heard yet;
- the id `""`, one phone without an id read at every pose, is today's single victim: its None
  is "below sensitivity" (censored), and a search of it alone decides exactly as the wrapped
  searcher does;
- a phone whose posterior meets the stop rule at the drone's cell is declared found there
  (`Choice("found", tx_id=...)`), whichever phone the drone was heading for, and is not
  searched again; `final` is set when no phone heard is left;
- otherwise the drone goes for the *target*: the phone not yet found with the least
  posterior-expected path distance from the drone, re-chosen at every decision (`switch` < 1
  keeps the current one until another's is below `switch` times its own; measured on both
  paper plans, K = 3, noisy, 50 searches, descent: switch 1.0, 0.9 and 0.75 give tour ratios
  1.56, 1.60 and 1.70 at the same found-all; `rule="strongest"`, the phone with the strongest
  of its last few readings, 2.17 with fewer found); the wrapped
  searcher's own move rule (the Q-table on that phone's belief state, descent, infotaxis)
  chooses the move. The visit counts behind the
  tabu are the drone's, shared by every phone's searcher;
- before any phone is heard a scout searcher moves the drone; it reads each step in which no
  phone was heard as "no signal" (the best guess: every phone is out of range), and is
  dropped at the first reading.

At most `max_phones` ids are followed (a flood of made-up ids cannot exhaust memory); the ids
beyond are counted in `ignored_ids`.
"""

from __future__ import annotations

import copy
import time
from typing import Any

import numpy as np

from companion.search.api import Choice, Observed

__all__ = ["MAX_PHONES", "TARGET_RULES", "UNNAMED", "MultiSearcher", "supports_multi"]

MAX_PHONES = 32
TARGET_RULES = ("expected_path", "strongest")
UNNAMED = ""  # the id of the one phone without an id (read every pose; None is no signal)


def supports_multi(searcher: Any) -> bool:
    """Whether `searcher` can be copied per phone (a belief searcher: `core`, `count`, `move`)."""
    return all(hasattr(searcher, a) for a in ("core", "count", "move"))


class MultiSearcher:
    """A search for every phone heard (the module docstring); a `Searcher`."""

    def __init__(self, prototype: Any, *, switch: float = 1.0,
                 max_phones: int = MAX_PHONES, rule: str = "expected_path") -> None:
        if not supports_multi(prototype):
            raise ValueError(f"the {getattr(prototype, 'name', prototype)!r} searcher keeps no "
                             "belief to copy per phone (multi-victim: q, descent, infotaxis, "
                             "sa_infotaxis)")
        if not 0.0 < switch <= 1.0 or max_phones < 1:
            raise ValueError("switch must be in (0, 1] and max_phones >= 1")
        if rule not in TARGET_RULES:
            raise ValueError(f"unknown target rule {rule!r} (known: {', '.join(TARGET_RULES)})")
        self.rule = rule
        self.prototype = prototype
        self.name = prototype.name
        self.switch = switch
        self.max_phones = max_phones
        self.decision_s: list[float] = []
        self.phones: dict[str, Any] = {}
        self.found: list[str] = []
        self.target = ""
        self.ignored_ids: set[str] = set()

    @property
    def core(self) -> Any:
        """The belief the ground shows: the target phone's (the scout's before any is heard)."""
        return self._lead().core

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self._rng = rng
        self._cell, self._heading = cell, heading_deg
        self.phones = {}
        self.found = []
        self.target = ""
        self.ignored_ids = set()
        self.decision_s = []
        self._visits = np.zeros(self.prototype.core.plan.n_cells, dtype=np.int64)
        self._scout: Any | None = self._spawn()

    def _spawn(self) -> Any:
        """A fresh copy of the prototype: shared model and tables, a posterior of its own."""
        sub = copy.copy(self.prototype)
        sub.core = copy.copy(self.prototype.core)
        sub.reset(self._cell, self._heading, self._rng)
        sub.visits = self._visits  # one drone: one visit count (infotaxis keeps none)
        return sub

    def _lead(self) -> Any:
        if self.target in self.phones:
            return self.phones[self.target]
        if self._scout is not None:
            return self._scout
        return next(iter(self.phones.values()), self.prototype)

    def decide(self, obs: Observed) -> Choice:
        t0 = time.perf_counter()
        choice = self._decide(obs)
        self.decision_s.append(time.perf_counter() - t0)
        return choice

    def _decide(self, obs: Observed) -> Choice:
        self._cell = obs.cell
        readings = obs.readings or ((UNNAMED, obs.rss_dbm),)
        self._fold(obs, readings)
        lead = self._scout if not self.phones else None
        self.count(obs)
        if lead is not None:  # nothing heard yet: the scout reads this step as no signal
            lead.core.observe(Observed(obs.cell, obs.heading_deg, None, obs.blocked))
            return self._move(lead, obs)
        for tx_id, sub in self.phones.items():
            if tx_id not in self.found and sub.core.declares:
                self.found.append(tx_id)
                left = [i for i in self.phones if i not in self.found]
                if self.target == tx_id:
                    self.target = ""
                base = sub.core.found_choice()
                return Choice("found", reason=base.reason, tx_id=tx_id, final=not left)
        target = self._choose_target(obs.cell)
        return self._move(self.phones[target], Observed(obs.cell, obs.heading_deg,
                                                         self._z.get(target), obs.blocked))

    def _fold(self, obs: Observed, readings: tuple[tuple[str, float | None], ...]) -> None:
        """Every phone's reading into its posterior."""
        self._z: dict[str, float | None] = {}
        seen: set[str] = set()
        for tx_id, z in readings:
            if tx_id in seen:
                continue  # one reading per id and step: the first
            seen.add(tx_id)
            if tx_id in self.found:
                continue
            sub = self.phones.get(tx_id)
            if sub is None:
                if z is None and tx_id != UNNAMED:
                    continue  # an id known only as "not heard" is not a phone heard
                if len(self.phones) >= self.max_phones:
                    self.ignored_ids.add(tx_id)
                    continue
                sub = self.phones[tx_id] = self._spawn()
                self._scout = None
            if z is None and tx_id != UNNAMED:
                sub.core.locate(obs)
            else:
                sub.core.observe(Observed(obs.cell, obs.heading_deg, z, obs.blocked))
            self._z[tx_id] = z
        for tx_id, sub in self.phones.items():  # phones heard before, absent from this step
            if tx_id not in seen and tx_id not in self.found:
                sub.core.locate(obs)

    def count(self, obs: Observed) -> None:
        """One visit of the drone, counted once: by the scout before any phone is heard, then
        by a phone's searcher (every copy shares the one array)."""
        counter = self._scout if self._scout is not None else next(iter(self.phones.values()))
        counter.count(obs)

    def _choose_target(self, cell: int) -> str:
        """The phone to go for (the module docstring's rule)."""
        left = [i for i in self.phones if i not in self.found]
        if self.rule == "expected_path":
            cost = {i: self.phones[i].core.expected_path_m(cell) for i in left}
        else:  # strongest: the loudest of the last few readings (-dBm: lower is better)
            cost = {i: -_finite(self.phones[i].core.z_best) for i in left}
        best = min(left, key=lambda i: (cost[i], i))
        if self.target not in cost or (
                cost[best] < self.switch * cost[self.target] if self.rule == "expected_path"
                else cost[best] < cost[self.target] - 3.0):
            self.target = best
        return self.target

    def _move(self, sub: Any, obs: Observed) -> Choice:
        a = int(sub.move(obs))
        if a < 0:
            return Choice("give_up", reason="no move allowed from this cell")
        return Choice("move", a)


def _finite(z: float) -> float:
    """A reading, with no reading (NaN) as the weakest possible."""
    return -400.0 if z != z else float(z)
