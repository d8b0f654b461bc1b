"""Greedy RSS ascent: keep flying while the reading rises, turn at random when it falls.

The baseline of docs/DESIGN.md section 9. It declares the victim found when a reading reaches the
found threshold. It knows the plan (so it never picks a move the plan forbids) and nothing else.
"""

from __future__ import annotations

import numpy as np

from companion.search.api import Choice, Observed
from companion.search.plan import KnownPlan

__all__ = ["GreedyAscent"]


class GreedyAscent:
    """Greedy RSS ascent on a known plan (a `Searcher`)."""

    name = "greedy"

    def __init__(self, *, plan: KnownPlan, threshold_dbm: float) -> None:
        self._plan = plan
        self._threshold = threshold_dbm
        self._rng = np.random.default_rng(0)
        self._prev: float | None = None
        self._last = -1
        self._refused: set[int] = set()

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self._rng = rng
        self._prev = None
        self._last = int(round(heading_deg / 45.0)) % 8
        self._refused = set()

    def decide(self, obs: Observed) -> Choice:
        if obs.blocked:
            self._refused.add(self._last)
            return self._random(obs.cell, avoid=set())
        self._refused = set()
        rss = obs.rss_dbm
        if rss is not None and rss >= self._threshold:
            return Choice("found", reason=f"{rss:.1f} dBm >= {self._threshold:.1f} dBm")
        level = rss if rss is not None else -np.inf
        rising = self._prev is None or level > self._prev
        self._prev = level
        if rising and self._plan.next_state[obs.cell, self._last] >= 0:
            return Choice("move", self._last)
        return self._random(obs.cell, avoid={self._last, (self._last + 4) % 8})

    def _random(self, cell: int, *, avoid: set[int]) -> Choice:
        options = [a for a in self._plan.allowed(cell) if a not in self._refused]
        preferred = [a for a in options if a not in avoid] or options
        if not preferred:
            return Choice("give_up", reason="every move from this cell is refused")
        self._last = int(preferred[int(self._rng.integers(len(preferred)))])
        return Choice("move", self._last)
