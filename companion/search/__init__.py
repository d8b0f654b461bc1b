"""Searching for a victim whose position is unknown (docs/DESIGN.md sections 8 and 9).

`api` holds the one interface every searcher implements (the Q-policy on a belief, infotaxis,
greedy RSS ascent, the cell policy that knows the answer): the evaluation, the benchmark, the
Gymnasium environment and the flight loop all drive a searcher through it, one decision per
arrival at a cell.
"""

from companion.search.api import Choice, Observed, Searcher

__all__ = ["Choice", "Observed", "Searcher"]
