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
