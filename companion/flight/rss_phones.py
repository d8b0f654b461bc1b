"""Several phones on one RSS key (issue 18): a search step's reading per transmitter id.

A receiver that hears frames tags each sample with the phone's `tx_id` (docs/DESIGN.md
section 5). Poses arrive at 10 Hz or more while a phone sends about two frames a second, so
most samples of a phone are null ("no frame of it decoded since the previous pose"); what the
search decides on is the step. `PhoneReadings` keeps, per id followed, the last reading with a
signal since the step began (`take` closes the step and begins the next): a phone not heard in
the whole step is None, "not heard", which says nothing about where it is.

`StepView` turns a step into the searcher's `Observed`: every id's reading for a searcher that
keeps a belief per phone (`MultiSearcher`); for any other searcher (a cell policy, greedy
ascent) the readings of one id only, the first heard, so that the readings of two phones are
never mixed. A stream without ids is read as before: one number, None for no signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.search.api import Observed

__all__ = ["PhoneReadings", "Readings", "StepView", "Viewed"]

Readings = tuple[tuple[str, float | None], ...]


class PhoneReadings:
    """Per id followed, the last reading with a signal of the current step (event loop only).

    The ids are bounded by the input that feeds it (`RssInput.max_ids`)."""

    def __init__(self) -> None:
        self._step: dict[str, float | None] = {}
        self._last_t: dict[str, float] = {}
        self.heard: list[str] = []
        """Ids in the order their first reading with a signal arrived."""

    @property
    def tagged(self) -> bool:
        """Whether any sample carried a `tx_id`."""
        return bool(self._last_t)

    @property
    def ids(self) -> tuple[str, ...]:
        """Every id followed, in the order its first sample arrived."""
        return tuple(self._last_t)

    def add(self, tx_id: str, rss_dbm: float | None, t: float) -> None:
        """A sample of `tx_id` taken at `t` (receiver s); None: no frame of it decoded."""
        self._last_t[tx_id] = t
        if rss_dbm is not None:
            self._step[tx_id] = rss_dbm
            if tx_id not in self.heard:
                self.heard.append(tx_id)
        else:
            self._step.setdefault(tx_id, None)

    def complete(self, t: float) -> bool:
        """Whether every id followed has a sample taken at or after `t` (a pose's batch)."""
        return all(last >= t for last in self._last_t.values())

    def take(self) -> Readings:
        """The step's reading of every id followed (None: not heard), and a new step begins."""
        out = tuple((i, self._step.get(i)) for i in self._last_t)
        self._step = {}
        return out

    def begin(self) -> None:
        """Forget what the current step heard (the search starts, or resumes, here)."""
        self._step = {}


@dataclass(frozen=True)
class Viewed:
    """The searcher's observation of a step, the reading reported for it, and the id a
    single-phone searcher began to follow in this step (None: no change)."""

    obs: Observed
    rss_dbm: float | None
    followed_now: str | None = None


class StepView:
    """What a searcher is told of a step (the module docstring); `multi`: it takes every id."""

    def __init__(self, *, multi: bool) -> None:
        self.multi = multi
        self.followed: str | None = None
        """The one id a single-phone searcher follows (None: none heard yet, or multi)."""

    def view(self, cell: int, heading_deg: float, rss_dbm: float | None, blocked: bool,
             readings: Readings | None) -> Viewed:
        """`readings` None: a stream without ids, `rss_dbm` is the step's reading."""
        if readings is None:
            return Viewed(Observed(cell, heading_deg, rss_dbm, blocked), rss_dbm)
        if self.multi:
            best = _strongest(readings)
            return Viewed(Observed(cell, heading_deg, best, blocked, readings), best)
        now = None
        if self.followed is None:
            heard = [i for i, z in readings if z is not None]
            if heard:
                self.followed = now = heard[0]
        z = dict(readings).get(self.followed) if self.followed is not None else None
        return Viewed(Observed(cell, heading_deg, z, blocked), z, now)


def _strongest(readings: Readings) -> float | None:
    """The strongest reading of the step (what the status reports), None: none heard."""
    values = [z for _, z in readings if z is not None and math.isfinite(z)]
    return max(values) if values else None
