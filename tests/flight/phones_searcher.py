"""A test searcher for several phones that declares too soon: it tests the judging, not a search.

`companion fly --searcher phones_searcher:declare_first_heard` (tests/flight on PYTHONPATH):
it moves south (to the outer wall, then refused there) until a phone is heard, then declares
that phone found where the drone is, as its last declaration. The victims flown to are far
from the start, so the declaration is a false find.
"""

from __future__ import annotations

import numpy as np

from companion.search.api import Choice, Observed
from rf_world.mission import Mission

__all__ = ["DeclareFirstHeard", "declare_first_heard"]


class DeclareFirstHeard:
    """Declares the first phone heard at once (a `Searcher` that reads every phone)."""

    name = "declare_first_heard"
    reads_phones = True

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self.steps = 0

    def decide(self, obs: Observed) -> Choice:
        self.steps += 1
        heard = [i for i, z in obs.readings if z is not None]
        if heard:
            return Choice("found", reason="first heard", tx_id=heard[0], final=True)
        if self.steps > 200:
            return Choice("give_up", reason="no phone heard")
        return Choice("move", 4)  # south


def declare_first_heard(mission: Mission) -> DeclareFirstHeard:
    return DeclareFirstHeard()
