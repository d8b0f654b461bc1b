"""What `companion fly` flies: a searcher, ready with the grid it navigates.

A cell policy (`--policy q.npz`, trained for the mission's victim) is flown as
`companion.search.cell.CellPolicySearcher`, without rf_world. A searcher for a victim nobody
knows needs the building's plan (a rescue team has the drawings) and may use rf_world's
geometry and radio model on it (docs/DESIGN.md section 1); it never gets the victim's
position: the
mission is read here with `victim.position` removed before it is parsed, so nothing in the
flight can read it. rf_world is imported only on this path: the paper's cell policies fly
without it.

`--searcher KIND` names one of `companion.search.kinds.SEARCHER_KINDS`, or
`MODULE:FUNCTION`, a callable `(mission) -> Searcher` of one's own; `--policy g.npz` with
`"victims": "random"` in its meta is flown as the `q` searcher.

A searcher that keeps a belief (q, descent, infotaxis, sa_infotaxis) flies inside a
`companion.search.multi.MultiSearcher`: one belief per phone heard when the receiver tags its
samples with `tx_id`; over the one phone of a receiver without ids it decides exactly as the
searcher itself.
"""

from __future__ import annotations

import importlib
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from companion.flight.mission_file import FlightMission
from companion.policy import GridMeta, PolicyExpectation, load_policy
from companion.search.cell import CellPolicySearcher

if TYPE_CHECKING:
    from companion.search.api import Searcher
    from rf_world.mission import Mission

__all__ = ["FlownSearcher", "build_searcher", "cell_policy_flyer", "plan_mission",
           "policy_victims", "what_flies"]


@dataclass(frozen=True)
class FlownSearcher:
    """A searcher ready to fly: itself, the grid it navigates, the found level it reports."""

    searcher: Searcher
    grid: GridMeta
    threshold_dbm: float
    label: str
    n_cells: int
    moves: np.ndarray | None = None
    """`[S, 8]` the cell each move leads to on the plan (-1: not allowed), the way home is
    found on; None for a cell policy (no plan: the flight learns the moves it flies)."""


def what_flies(*, policy: str | None, searcher: str | None, mission_path: str | None,
               mission: FlightMission | None) -> FlownSearcher:
    """The searcher of `--policy`/`--searcher` (a policy over random victims is the `q`
    searcher; a cell policy flies as itself). ValueError or PolicyError naming the flag."""
    kind = searcher
    if kind is None and policy is None:
        raise ValueError("give --policy q.npz or --searcher KIND")
    if kind is None and policy is not None and policy_victims(policy) == "random":
        kind = "q"  # a policy trained over random victims searches; it is the q searcher
    if kind is None:
        assert policy is not None  # noqa: S101 - for mypy: one of the two, checked above
        return cell_policy_flyer(policy, mission)
    if mission is None or mission_path is None:
        flag = "--searcher" if searcher else f"--policy {policy} (victims: random)"
        raise ValueError(f"{flag}: needs --mission (or the positional MISSION), the building's "
                         "plan it searches")
    return build_searcher(kind, mission_path, policy=policy, expect_grid=mission.grid())


def cell_policy_flyer(path: str | Path, mission: FlightMission | None) -> FlownSearcher:
    """A cell policy flown as a searcher; `mission`, when given, must be the policy's own."""
    expect = None
    if mission is not None:
        expect = PolicyExpectation(mission_name=mission.name, grid=mission.grid())
    policy = load_policy(path, expect)
    return FlownSearcher(searcher=CellPolicySearcher(policy), grid=policy.grid,
                         threshold_dbm=policy.meta.threshold_dbm,
                         label=f"policy {path} (mission {policy.meta.mission_name}, "
                               f"{policy.grid.n_states} states)",
                         n_cells=policy.grid.n_states)


def policy_victims(path: str | Path) -> str:
    """`random` for a policy trained over random victims, else `mission` (the cell policies).

    Read from the archive's `meta` (top-level `victims`, or under `extra`); a file that cannot
    be read that way is left to `load_policy`, which names the problem."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(str(npz["meta"])) if "meta" in npz.files else {}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return "mission"
    if not isinstance(meta, dict):
        return "mission"
    extra = meta.get("extra")
    victims = meta.get("victims", extra.get("victims") if isinstance(extra, dict) else None)
    return "random" if victims == "random" else "mission"


def plan_mission(path: str | Path) -> Mission:
    """The mission at `path` as the flight may know it: every victim's position dropped
    unread (`victim.position`, `victims[i].position`).

    Raises `rf_world.errors.MissionError` naming the file and key."""
    from rf_world.mission import load_mission

    return load_mission(path, redact_positions=True)


def build_searcher(kind: str, mission_path: str | Path, *, policy: str | Path | None,
                   expect_grid: GridMeta | None = None) -> FlownSearcher:
    """The searcher `kind` for the plan of the mission at `mission_path`.

    ValueError on bad input, naming `--searcher`, the policy, or the mission's file and key."""
    from companion.search.factory import SEARCHER_KINDS, make_searcher
    from companion.search.plan import KnownPlan
    from rf_world.compiled import compile_mission
    from rf_world.errors import RfWorldError

    try:
        mission = plan_mission(mission_path)
    except RfWorldError as exc:
        raise ValueError(str(exc)) from exc
    plan = KnownPlan.of(compile_mission(mission))  # compiled once, handed on as a whole
    if expect_grid is not None and plan.grid.differences(expect_grid):
        raise ValueError(f"{mission_path}: the plan's grid and the flight mission's differ: "
                         + "; ".join(plan.grid.differences(expect_grid)))
    if ":" in kind:
        searcher = _custom(kind, mission)
    elif kind not in SEARCHER_KINDS:
        raise ValueError(f"--searcher: unknown searcher {kind!r} (known: "
                         f"{', '.join(SEARCHER_KINDS)}, or MODULE:FUNCTION)")
    else:
        try:
            searcher = make_searcher(kind, plan.world, policy=None if policy is None
                                     else Path(policy), plan=plan)
        except (ValueError, RfWorldError) as exc:
            where = f"--policy {policy}" if policy is not None else f"--searcher {kind}"
            raise ValueError(f"{where}: {exc}") from exc
        searcher = _per_phone(searcher)
    _warm_up(searcher, plan.start_cell)
    threshold = plan.world.search_threshold_dbm  # only reported: a searcher decides itself
    label = kind if policy is None else f"{kind} ({policy})"
    n_cells = int(plan.free.sum())
    return FlownSearcher(searcher=searcher, grid=plan.grid, threshold_dbm=threshold,
                         label=f"searcher {label} on the plan of {mission_path} "
                               f"({n_cells} free cells)", n_cells=n_cells,
                         moves=plan.next_state)


def _per_phone(searcher: Searcher) -> Searcher:
    """A belief searcher wrapped to search every phone heard (others as they are)."""
    from companion.search.multi import MultiSearcher, supports_multi

    return MultiSearcher(searcher) if supports_multi(searcher) else searcher


def _warm_up(searcher: Searcher, cell: int) -> None:
    """Two decisions at the take-off cell before the flight (no signal, then a reading), so
    that compiling (numba) or caching is not paid at the first decision in flight. The flight
    resets the searcher when its search begins, which forgets them (the `Searcher` contract)."""
    from companion.search.api import Observed

    searcher.reset(cell, 0.0, np.random.default_rng(0))
    searcher.decide(Observed(cell, 0.0, None))
    searcher.decide(Observed(cell, 0.0, -80.0))
    if hasattr(searcher, "phones"):  # a MultiSearcher: a phone heard, then not heard
        searcher.reset(cell, 0.0, np.random.default_rng(0))
        searcher.decide(Observed(cell, 0.0, None, readings=(("warm-up", -80.0),)))
        searcher.decide(Observed(cell, 0.0, None, readings=(("warm-up", None),)))


def _custom(spec: str, mission: Mission) -> Searcher:
    module_name, _, func_name = spec.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), func_name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"--searcher {spec}: cannot import it ({exc})") from exc
    if not callable(factory):
        raise ValueError(f"--searcher {spec}: not callable")
    searcher: Searcher = factory(mission)
    for attr in ("name", "reset", "decide"):
        if not hasattr(searcher, attr):
            raise ValueError(f"--searcher {spec}: what it returned has no {attr!r} "
                             "(not a companion.search.Searcher)")
    return searcher
