"""A team of drones in the simulated world (issue 19's evaluation): geometry, sharing, safety."""

from __future__ import annotations

import json

import numpy as np
import pytest

from companion.cli import main
from companion.evaluation.several import PhonesWorld, draw_victim_sets
from companion.evaluation.team import (
    _plan_moves,
    _SharedBeliefs,
    run_team_search,
    segment_gap_m,
    team_starts,
    team_worlds,
)
from companion.evaluation.truth import WorldDraw
from companion.search.api import Observed
from companion.search.factory import make_searcher
from companion.search.plan import KnownPlan
from rf_world.geometry import FloorPlanGeometry

NOISY = WorldDraw(sigma_db=6.0, corr_m=6.0, fading="rician", rician_k_db=6.0, noise_db=2.0)


def test_segment_gap_closed_forms():
    assert segment_gap_m((0, 0), (1, 1), (1, 0), (0, 1)) == pytest.approx(0.0)  # diagonals cross
    assert segment_gap_m((0, 0), (1, 0), (1, 0), (0, 0)) == pytest.approx(0.0)  # a swap
    assert segment_gap_m((0, 0), (1, 0), (0, 1), (1, 1)) == pytest.approx(1.0)  # side by side
    assert segment_gap_m((0, 0), (0, 0), (3, 4), (3, 4)) == pytest.approx(5.0)  # both holding
    # one holds, the other passes it at 0.5 m: the closest approach, mid-move
    assert segment_gap_m((0, 0), (2, 0), (1, 0.5), (1, 0.5)) == pytest.approx(0.5)


def test_take_off_cells_are_free_and_spaced(door):
    plan = KnownPlan.of(door)
    cells = team_starts(plan, 4)
    assert cells[0] == plan.start_cell and len(set(cells)) == 4
    for i, a in enumerate(cells):
        assert plan.free[a]
        for b in cells[i + 1:]:
            assert np.hypot(*(plan.xy[a] - plan.xy[b])) >= plan.spacing_m - 1e-9


def _team(door, uavs: int, share: bool, seed: int = 0):
    plan = KnownPlan.of(door)
    victims = draw_victim_sets(plan, 1, 2, np.random.default_rng(4), min_apart_m=4.0)[0]
    worlds = team_worlds(PhonesWorld(mission=door, victims=victims, world_seed=(2, 0),
                                     draw=NOISY, plan=plan), uavs)
    return run_team_search(make_searcher("descent", door, plan=plan), worlds, method="descent",
                           search=0, search_rng=np.random.default_rng(seed),
                           world_rngs=[np.random.default_rng((1, u)) for u in range(uavs)],
                           geometry=FloorPlanGeometry(door.floorplan), share=share)


@pytest.mark.parametrize("share", [True, False])
def test_a_team_finds_both_phones_without_a_near_miss_and_repeats_under_a_seed(door, share):
    run = _team(door, 3, share)
    assert run.found_all and run.near_misses == 0 and run.wall_penetrations == 0
    assert run.time_to_all_s is not None and run.time_to_all_s > 0
    assert set(run.found_by) <= {1, 2, 3}
    again = _team(door, 3, share)
    assert again.cells == run.cells and again.found_by == run.found_by


def test_the_same_observations_give_every_drone_the_same_posterior_and_moves(door):
    """What makes a central planner unnecessary: two drones' copies of the team's beliefs,
    fed the same observations in the same order, hold the same posterior and plan the same
    moves for everyone."""
    plan = KnownPlan.of(door)
    proto = make_searcher("descent", door, plan=plan)
    cells = team_starts(plan, 2)
    copies = [_SharedBeliefs(proto, 2, np.random.default_rng(0), cells[0]) for _ in range(2)]
    rng = np.random.default_rng(9)
    for _ in range(5):
        obs = [Observed(c, 0.0, None, readings=(("a", float(rng.uniform(-80, -50))),
                                                ("b", None if rng.random() < 0.5 else -70.0)))
               for c in cells]
        plans = []
        for beliefs in copies:
            for u in range(2):
                beliefs.fold(u, obs[u])
            plans.append(_plan_moves(beliefs, obs, "assign"))
        assert plans[0] == plans[1]
        for tx_id in copies[0].multi.phones:
            np.testing.assert_array_equal(copies[0].multi.phones[tx_id].core.p,
                                          copies[1].multi.phones[tx_id].core.p)


def test_eval_uavs_writes_the_team_figures_and_names_bad_input(door_file, tmp_path, capsys):
    out = tmp_path / "team.json"
    rc = main(["eval", str(door_file), "--victims", "random:1", "--per-search", "2", "--uavs",
               "2", "--methods", "descent", "--seed", "3", "--json", str(out)])
    doc = json.loads(out.read_text())
    assert set(doc["methods"]) == {"descent", "descent_alone"} and doc["uavs"] == 2
    for key in ("found_all_rate", "time_to_all_s", "total_path_m", "false_find_rate",
                "near_misses", "out_of_battery"):
        assert key in doc["summary"]
    assert (rc == 0) == (doc["summary"]["found_all_rate"] >= 1.0)
    capsys.readouterr()
    assert main(["eval", str(door_file), "--victims", "random:1", "--uavs", "0"]) == 2
    assert "--uavs" in capsys.readouterr().err
