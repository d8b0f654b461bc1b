"""The searcher interface: one decision per arrival at a navigation cell.

A searcher is built for one known plan (grid, walls) and one receiver; it never sees the
victim's position or the world's random draws. The caller (evaluation, benchmark, flight loop,
Gymnasium environment) flies what it decides and tells it what the drone then observed:

    searcher.reset(cell, heading_deg, rng)
    choice = searcher.decide(Observed(cell, heading_deg, rss_dbm, blocked))   # again and again

Cells are navigation cells of the policy grid (`GridMeta.state(iy, ix)`, iy*nx + ix); actions are
the eight of docs/DESIGN.md section 2 (0 = N ... 7 = NW). `rss_dbm` is None when the receiver
reports no signal (below its sensitivity, docs/DESIGN.md section 4.6). `blocked` says the last
move was stopped by a wall: the drone is back in `cell`, and its heading is the refused action's.

Several phones (issue 18): `readings` holds this step's reading per transmitter id heard so far
(`tx_id` of docs/DESIGN.md section 5), None for an id of which no frame was decoded in the step.
A None there is "not heard now" (its frames may have collided, or none was sent), not "below
sensitivity": it carries no information about where the phone is. One phone without an id
leaves `readings` empty and `rss_dbm` is its reading, as before. A searcher for several phones
(`companion.search.multi.MultiSearcher`) declares each with `Choice("found", tx_id=...)`; the
caller records the declaration and goes on asking while `final` is False. A searcher for one
phone ignores `readings`; its `found` is final.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

__all__ = ["Choice", "Observed", "Searcher"]


@dataclass(frozen=True)
class Observed:
    """What the drone observes after arriving (or being stopped): where, facing where, reading."""

    cell: int
    heading_deg: float
    rss_dbm: float | None
    blocked: bool = False
    readings: tuple[tuple[str, float | None], ...] = ()
    """Per transmitter id, this step's reading (None: not heard in this step); see above."""


@dataclass(frozen=True)
class Choice:
    """`move` one step along `action`; `found`: declare the victim found here (the phone
    `tx_id` when several are searched; `final`: the search is over); `give_up`."""

    kind: Literal["move", "found", "give_up"]
    action: int = -1
    reason: str = ""
    tx_id: str = ""
    final: bool = True

    def __post_init__(self) -> None:
        if self.kind == "move" and not 0 <= self.action < 8:
            raise ValueError(f"a move needs an action in 0..7, got {self.action}")


class Searcher(Protocol):
    """A search policy for a victim at an unknown position (see the module docstring)."""

    @property
    def name(self) -> str: ...

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None: ...

    def decide(self, obs: Observed) -> Choice: ...
