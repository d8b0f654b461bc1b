"""The rf_world exception tree. Each carries its data as attributes."""

from __future__ import annotations

from typing import Any


class RfWorldError(Exception):
    """Base of every error rf_world raises on purpose."""


class MissionError(RfWorldError, ValueError):
    """A mission file is unreadable or invalid: names the file, the key path and the value."""

    def __init__(self, source: str, key: str, value: Any, problem: str) -> None:
        self.source = source
        self.key = key
        self.value = value
        self.problem = problem
        shown = "" if value is None else f" (got {value!r})"
        super().__init__(f"{source}: {key}: {problem}{shown}")


class MapError(RfWorldError):
    """An RSS map file is missing, damaged or does not match the mission."""


class EngineError(RfWorldError):
    """A propagation engine is unknown or not installed: names it and how to install it."""

    def __init__(self, engine: str, problem: str) -> None:
        self.engine = engine
        self.problem = problem
        super().__init__(f"engine {engine!r}: {problem}")


class NoFoundCellError(RfWorldError):
    """No free cell of a mission's map reaches the found threshold at any heading.

    Carries the threshold, the best reading (None when no free cell has any signal) and where
    it is: plan metres `x_m`, `y_m` and the receiver `heading` ("N".."NW", or "omni").
    """

    def __init__(self, mission: str, threshold_dbm: float, best_dbm: float | None,
                 x_m: float | None, y_m: float | None, heading: str | None) -> None:
        self.mission = mission
        self.threshold_dbm = threshold_dbm
        self.best_dbm = best_dbm
        self.x_m = x_m
        self.y_m = y_m
        self.heading = heading
        if best_dbm is None:
            best = "no free cell has any signal (every reading is below the sensitivity)"
        else:
            best = (f"the best reading is {best_dbm:.2f} dBm at x = {x_m:.2f} m, "
                    f"y = {y_m:.2f} m, heading {heading}")
        super().__init__(f"mission {mission!r}: no free cell reaches the found threshold "
                         f"{threshold_dbm:.2f} dBm; {best} (lower search.found_threshold_dbm, "
                         "or move the victim)")
