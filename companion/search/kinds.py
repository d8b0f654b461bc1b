"""The searcher kinds `--searcher` and `--methods` name (built by `companion.search.factory`).

Kept apart from the factory, which imports rf_world, so that `companion fly`'s help can list
them without the simulation: `q` (the Q-policy over random victims, `--policy g.npz`),
`descent` (the posterior-expected path distance, the measured best hand-made searcher),
`sa_infotaxis` (space-aware infotaxis), `infotaxis`, `greedy` (RSS ascent).
"""

from __future__ import annotations

__all__ = ["SEARCHER_KINDS"]

SEARCHER_KINDS = ("q", "descent", "sa_infotaxis", "infotaxis", "greedy")
