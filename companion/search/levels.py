"""The levels of a search for an unknown victim: the found threshold the searchers stop at
(docs/DESIGN.md section 4.5) and how far a drawn victim lies from the start (section 9.2)."""

from __future__ import annotations

from rf_world.compiled import CompiledMission
from rf_world.mission import Mission
from rf_world.radio.threshold import search_threshold_dbm

__all__ = ["MIN_VICTIM_PATH_M", "found_threshold"]

MIN_VICTIM_PATH_M = 10.0
"""A victim drawn at random lies at least this far (m of path) from the start (docs/DESIGN.md
section 9.2)."""


def found_threshold(mission: Mission | CompiledMission) -> float:
    """The found threshold an unknown-victim searcher uses (dBm, docs/DESIGN.md section 4.5):
    `search.found_threshold_dbm` when the mission sets it, else the ring rule
    (`rf_world.radio.threshold.search_threshold_dbm`; compiled once in a `CompiledMission`)."""
    if isinstance(mission, CompiledMission):
        return mission.search_threshold_dbm
    return search_threshold_dbm(mission)
