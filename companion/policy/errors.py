"""The one exception of policy files and decisions."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["PolicyError"]


class PolicyError(Exception):
    """A policy file is missing, damaged, foreign, or was trained for something else.

    `source` is the file (or `<policy>`), `problem` the headline, `differences` one line per
    mismatch when a policy is refused for another mission, grid or encoder.
    """

    def __init__(self, source: str, problem: str, differences: Iterable[str] = ()) -> None:
        self.source = source
        self.problem = problem
        self.differences = tuple(differences)
        text = f"{source}: {problem}"
        if self.differences:
            text += "".join(f"\n  - {d}" for d in self.differences)
        super().__init__(text)
