"""Several phones in one search (issue 18): the multi-victim searcher, the tour, the evaluation.

Differential where a closed form exists: `MultiSearcher` over the one unnamed phone flies
exactly the wrapped searcher's search; the exact tour equals a brute force over disc cells.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from companion.cli import main
from companion.evaluation.several import (
    PhonesWorld,
    draw_victim_sets,
    run_phones_search,
    summarise_phones,
    tour_of,
)
from companion.evaluation.several_eval import evaluate_phones
from companion.evaluation.tour import shortest_tour_m
from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.evaluation.victims import run_search
from companion.search.api import Observed
from companion.search.factory import make_searcher
from companion.search.multi import MultiSearcher
from companion.search.plan import KnownPlan
from rf_world.geometry import FloorPlanGeometry

NOISY = WorldDraw(sigma_db=6.0, corr_m=6.0, fading="rician", rician_k_db=6.0, noise_db=2.0)


@pytest.mark.parametrize("kind", ["descent", "sa_infotaxis"])
def test_one_unnamed_phone_is_searched_exactly_as_the_wrapped_searcher(door, kind):
    plan = KnownPlan.of(door)
    geometry = FloorPlanGeometry(door.floorplan)
    flown = []
    for wrap in (False, True):
        single = make_searcher(kind, door, plan=plan)
        searcher = MultiSearcher(single) if wrap else single
        truth = TruthWorld(mission=door, victim_xy=(12.0, 2.0), world_seed=(3, 0), draw=NOISY,
                           plan=plan)
        run = run_search(searcher, truth, method=kind, victim=0,
                         search_rng=np.random.default_rng(5),
                         world_rng=np.random.default_rng(6), geometry=geometry)
        flown.append((run.cells, run.outcome, run.declared_xy))
    assert flown[0][1] == "found"
    assert flown[1] == flown[0]


def test_the_exact_tour_is_the_brute_force_over_disc_cells(door):
    plan = KnownPlan.of(door)
    discs = [plan.within_m(plan.cell_of(12.0, 2.0), 2.0), plan.within_m(plan.cell_of(9.0, 8.0),
                                                                          2.0)]
    start = plan.start_cell

    def d(a: int, b: int) -> float:
        onehot = np.zeros(plan.n_cells, dtype=bool)
        onehot[b] = True
        return float(plan.path_m(onehot)[a])

    cells = [np.flatnonzero(x) for x in discs]
    brute = min(d(start, a) + d(a, b)
                for first, second in itertools.permutations(range(2))
                for a in cells[first] for b in cells[second])
    tour = shortest_tour_m(plan, start, discs)
    assert tour.exact and tour.length_m == pytest.approx(brute)
    one = shortest_tour_m(plan, start, discs[:1])
    truth_like = plan.path_m(discs[0])[start]
    assert one.length_m == pytest.approx(truth_like)


def _several(door, *, interference: bool, k: int = 2):
    plan = KnownPlan.of(door)
    sets = draw_victim_sets(plan, 1, k, np.random.default_rng(4), min_apart_m=4.0)
    return plan, PhonesWorld(mission=door, victims=sets[0], world_seed=(2, 0), draw=NOISY,
                             plan=plan, interference=interference)


def test_a_phone_not_heard_gets_no_evidence_and_an_unheard_id_no_belief(door):
    plan = KnownPlan.of(door)
    multi = MultiSearcher(make_searcher("descent", door, plan=plan))
    cell = plan.start_cell
    multi.reset(cell, 0.0, np.random.default_rng(0))
    multi.decide(Observed(cell, 0.0, None, readings=(("a", -60.0), ("b", None))))
    assert set(multi.phones) == {"a"}  # b was never heard: no belief for it
    before = multi.phones["a"].core.p.copy()
    multi.decide(Observed(cell, 0.0, None, readings=(("a", None), ("b", -70.0))))
    assert set(multi.phones) == {"a", "b"}
    np.testing.assert_array_equal(multi.phones["a"].core.p, before)
    multi.decide(Observed(cell, 0.0, None, readings=(("a", -50.0),)))
    assert not np.array_equal(multi.phones["a"].core.p, before)


def test_made_up_ids_beyond_the_cap_are_counted_not_followed(door):
    plan = KnownPlan.of(door)
    multi = MultiSearcher(make_searcher("descent", door, plan=plan), max_phones=3)
    cell = plan.start_cell
    multi.reset(cell, 0.0, np.random.default_rng(0))
    multi.decide(Observed(cell, 0.0, None,
                          readings=tuple((f"id{i}", -70.0) for i in range(10))))
    assert len(multi.phones) == 3 and len(multi.ignored_ids) == 7


def test_every_phone_is_declared_once_and_judged_on_its_own_victim(door):
    plan, world = _several(door, interference=True)
    geometry = FloorPlanGeometry(door.floorplan)
    tour = tour_of(world)
    run = run_phones_search(MultiSearcher(make_searcher("descent", door, plan=plan)), world,
                            method="descent", search=0, search_rng=np.random.default_rng(1),
                            world_rng=np.random.default_rng(2), geometry=geometry,
                            tour_m=tour.length_m)
    assert run.end == "final" and run.found_all, run
    for v, truth in zip(run.victims, world.truths, strict=True):
        assert v.declared_xy is not None
        assert v.distance_m == pytest.approx(np.hypot(v.declared_xy[0] - truth.victim_xy[0],
                                                      v.declared_xy[1] - truth.victim_xy[1]))
        assert v.distance_m <= door.search.found_radius_m + 1e-9
    assert run.path_m >= tour.length_m - 1e-9 and run.tour_ratio >= 1.0
    assert run.wall_penetrations == 0
    s = summarise_phones([run])
    assert s["found_all_rate"] == 1.0 and s["victim_success_rate"] == 1.0


def test_frames_collide_only_with_interference_on(door):
    """Heavy traffic (a phone on air a fifth of the time) so collisions are many."""
    for interference in (True, False):
        plan, world = _several(door, interference=interference, k=3)
        world.phones = tuple(type(p)(id=p.id, channel_hz=p.channel_hz, frames_per_s=20.0,
                                     airtime_s=0.01) for p in world.phones)
        rng = np.random.default_rng(0)
        world.start(rng)
        heard = 0
        for _ in range(50):
            heard += sum(z is not None for _i, z in
                         world.readings(plan.start_cell, 0.0, 1.0, rng))
        assert world.sent > 0 and heard > 0
        assert (world.lost > 0) == interference


def test_the_oracle_and_the_tour_bound_every_method(door):
    plan = KnownPlan.of(door)
    sets = draw_victim_sets(plan, 2, 2, np.random.default_rng(4), min_apart_m=4.0)
    searchers = {"descent": lambda: make_searcher("descent", door, plan=plan)}
    ev = evaluate_phones(door, sets, searchers=searchers,
                         methods=("descent", "cell_oracle", "shortest"), seed=0, world_seed=1,
                         draw=NOISY, plan=plan, oracle_episodes=3000)
    s = ev.summaries()
    assert s["shortest"]["tour_ratio"] == pytest.approx(1.0)
    assert s["cell_oracle"]["found_all_rate"] == 1.0
    for r in ev.runs["cell_oracle"] + ev.runs["descent"]:
        if r.found_all:
            assert r.tour_ratio >= 1.0 - 1e-9
    doc = ev.to_json()
    assert doc["per_search"] == 2 and set(doc["methods"]) == {"descent", "cell_oracle",
                                                               "shortest"}


TIMED = ("compute_s", "median_decision_ms", "decision_ms_median")


def _untimed(doc):
    """The document without its wall-clock figures (the only ones two runs may differ in)."""
    if isinstance(doc, dict):
        return {k: _untimed(v) for k, v in doc.items() if k not in TIMED}
    if isinstance(doc, list):
        return [_untimed(v) for v in doc]
    return doc


def _eval(door_file: Path, *extra: str) -> int:
    return main(["eval", str(door_file), "--victims", "random:2", "--methods", "descent",
                 "--seed", "3", *extra])


def test_eval_per_search_one_is_todays_evaluation(door_file, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert _eval(door_file, "--json", str(a)) == _eval(door_file, "--json", str(b),
                                                       "--per-search", "1")
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    assert _untimed(ja) == _untimed(jb)
    s = ja["summary"]
    assert s["found_all_rate"] == s["success_rate"] and s["tour_ratio"] == s["mean_ratio"]


def test_eval_per_search_writes_the_issue_figures_and_names_bad_input(door_file, tmp_path,
                                                                      capsys):
    out = tmp_path / "m.json"
    png = tmp_path / "m.png"
    rc = _eval(door_file, "--per-search", "2", "--json", str(out), "--plot", str(png))
    doc = json.loads(out.read_text())
    for key in ("found_all_rate", "victim_success_rate", "false_find_rate", "tour_ratio",
                "median_steps", "frames_lost_rate"):
        assert key in doc["summary"]
    assert png.stat().st_size > 10_000
    assert (rc == 0) == (doc["summary"]["found_all_rate"] >= 1.0)
    capsys.readouterr()
    assert _eval(door_file, "--per-search", "0") == 2
    assert "--per-search" in capsys.readouterr().err
    assert main(["eval", str(door_file), "--victims", "random:1", "--per-search", "2",
                 "--methods", "greedy"]) == 2
    assert "greedy" in capsys.readouterr().err
