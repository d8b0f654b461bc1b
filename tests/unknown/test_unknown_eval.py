"""The unknown-victim evaluation on the door plan: victims, the truth, the runner, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from companion.cli import main
from companion.evaluation.oracle import OracleTrainer
from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.evaluation.victims import (
    MIN_PATH_M,
    draw_victims,
    evaluate_unknown,
    run_search,
    run_shortest,
)
from companion.search.api import Choice, Observed
from companion.search.factory import make_searcher
from companion.search.plan import KnownPlan
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission

NOISY = {"sigma_db": 6.0, "fading": "rician", "rician_k_db": 6.0, "noise_db": 2.0}


class DeclareAtOnce:
    """Declares the victim found at the start, whatever it reads."""

    name = "declare_at_once"

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        pass

    def decide(self, obs: Observed) -> Choice:
        return Choice("found", reason="at once")


class PushEast:
    """Flies east for ever: into the wall at x = 7, which stops it every time."""

    name = "push_east"

    def __init__(self) -> None:
        self.blocked_seen = 0

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self.blocked_seen = 0

    def decide(self, obs: Observed) -> Choice:
        self.blocked_seen += obs.blocked
        return Choice("move", 2)


def _truth(m: Mission, xy: tuple[float, float], seed: int = 5, **draw: object) -> TruthWorld:
    return TruthWorld(mission=m, victim_xy=xy, world_seed=seed,
                      draw=WorldDraw(**draw) if draw else WorldDraw())  # type: ignore[arg-type]


def test_victims_are_reachable_far_enough_and_seeded(door: Mission) -> None:
    plan = KnownPlan.of(door)
    v = draw_victims(plan, 200, np.random.default_rng(1))
    start = np.zeros(plan.n_cells, dtype=bool)
    start[plan.start_cell] = True
    dist = plan.path_m(start)
    cells = [plan.cell_of(x, y) for x, y in v]
    assert all(plan.free[c] and np.isfinite(dist[c]) and dist[c] >= MIN_PATH_M for c in cells)
    assert not any(x > 10 and y > 6 for x, y in v)  # the closed room is never drawn
    assert len(set(cells)) > 10
    assert v == draw_victims(plan, 200, np.random.default_rng(1))
    assert v != draw_victims(plan, 200, np.random.default_rng(2))
    with pytest.raises(ValueError, match="> 0"):
        draw_victims(plan, 0, np.random.default_rng(1))


def test_truth_readings_sensitivity_found_cells_and_shadowing(door: Mission) -> None:
    clean = _truth(door, (12.0, 2.0))
    rng = np.random.default_rng(0)
    c = clean.plan.cell_of(2, 2)
    assert clean.reading(c, 90.0, rng) == pytest.approx(clean.mean_dbm[0, c])
    # found cells: free cells within found_radius_m (2 m) of the victim, horizontally
    d = np.hypot(*(clean.plan.xy - np.array([12.0, 2.0])).T)
    assert np.array_equal(clean.true_found, (d <= 2.0 + 1e-9) & clean.plan.free)
    assert clean.true_found.sum() >= 9
    a, b = _truth(door, (12.0, 2.0), 5, sigma_db=6.0), _truth(door, (12.0, 2.0), 6, sigma_db=6.0)
    again = _truth(door, (12.0, 2.0), 5, sigma_db=6.0)
    assert np.array_equal(a.shadowing_db, again.shadowing_db)
    assert not np.allclose(a.shadowing_db, b.shadowing_db)
    assert 2.0 < np.std(a.shadowing_db) < 12.0
    assert clean.sensitivity_dbm == door.uav.receiver.sensitivity_dbm
    deaf = _truth(door, (12.0, 2.0))
    deaf.sensitivity_dbm = 0.0  # a receiver that hears nothing of this victim
    assert deaf.reading(c, 0.0, rng) is None


def test_shortest_greedy_and_oracle_on_the_door_plan(door: Mission) -> None:
    truth = _truth(door, (12.0, 2.0))
    geo = FloorPlanGeometry(door.floorplan)
    short = run_shortest(truth, victim=0, geometry=geo)
    assert short.success and short.spl == 1.0 and short.ratio == 1.0
    assert short.path_m == pytest.approx(truth.shortest_m[truth.plan.start_cell])
    assert short.path_m > 10.0  # through the door: longer than the straight 8 m
    assert short.wall_penetrations == 0
    oracle = OracleTrainer(episodes=3000).searcher(truth)
    fly = run_search(oracle, truth, method="cell_oracle", victim=0,
                     search_rng=np.random.default_rng(0), world_rng=np.random.default_rng(1),
                     geometry=geo)
    assert fly.success and fly.outcome == "found" and fly.wall_penetrations == 0
    assert 0.5 < fly.spl <= 1.0 and fly.path_m >= short.path_m - 1e-9
    noisy = _truth(door, (12.0, 2.0), 3, **NOISY)
    fly = run_search(OracleTrainer(episodes=3000).searcher(noisy), noisy, method="cell_oracle",
                     victim=0, search_rng=np.random.default_rng(0),
                     world_rng=np.random.default_rng(1), geometry=geo)
    assert fly.success  # it knows the answer: noise does not fool its stop
    greedy = make_searcher("greedy", door, plan=truth.plan)
    g = run_search(greedy, truth, method="greedy", victim=0, search_rng=np.random.default_rng(0),
                   world_rng=np.random.default_rng(1), geometry=geo)
    assert g.outcome in ("found", "false_find", "budget", "give_up", "stuck")
    assert g.wall_penetrations == 0 and g.steps <= door.search.max_steps
    assert g.decisions >= 1 and g.compute_s >= 0


def test_a_declaration_far_from_the_victim_is_a_false_find(door: Mission) -> None:
    truth = _truth(door, (12.0, 2.0))
    run = run_search(DeclareAtOnce(), truth, method="x", victim=0,
                     search_rng=np.random.default_rng(0), world_rng=np.random.default_rng(0),
                     geometry=FloorPlanGeometry(door.floorplan))
    assert run.outcome == "false_find" and run.false_find and not run.success
    assert run.spl == 0.0 and run.steps == 0 and run.declared_xy == (2.0, 2.0)


def test_a_refused_move_stays_put_and_counts_a_block(door: Mission) -> None:
    truth = _truth(door, (12.0, 2.0))
    s = PushEast()
    run = run_search(s, truth, method="x", victim=0, search_rng=np.random.default_rng(0),
                     world_rng=np.random.default_rng(0),
                     geometry=FloorPlanGeometry(door.floorplan))
    assert run.end_xy == (6.0, 2.0)  # flew east to the wall at x = 7, then stopped there
    assert run.steps == 4 and run.outcome == "stuck"
    assert run.wall_blocks == door.search.max_steps + 1 and s.blocked_seen >= run.wall_blocks - 1
    assert run.wall_penetrations == 0


def test_evaluation_json_summary_keys(door: Mission) -> None:
    plan = KnownPlan.of(door)
    victims = draw_victims(plan, 3, np.random.default_rng(0))
    ev = evaluate_unknown(door, victims, searchers={"greedy": lambda: make_searcher(
        "greedy", door, plan=plan)}, methods=("greedy", "cell_oracle", "shortest"), seed=0,
        world_seed=9, draw=WorldDraw(**NOISY), plan=plan, oracle_episodes=2000)  # type: ignore[arg-type]
    out = ev.to_json()
    for key in ("success_rate", "false_find_rate", "spl", "mean_ratio", "median_steps"):
        assert key in out["summary"]
        for m in ("greedy", "cell_oracle", "shortest"):
            assert key in out["methods"][m]["summary"]
    assert out["summary"]["method"] == "greedy"
    assert len(out["methods"]["shortest"]["per_victim"]) == 3
    assert out["methods"]["shortest"]["summary"]["spl"] == 1.0
    assert out["world"]["sigma_db"] == 6.0 and out["world_seed"] == 9
    json.dumps(out)


def test_cli_json_plot_and_table(door_file: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    js, png = tmp_path / "u.json", tmp_path / "u.png"
    rc = main(["eval", str(door_file), "--victims", "random:4", "--seed", "2", "--world-seed",
               "3", "--json", str(js), "--plot", str(png), "--methods", "greedy,shortest",
               "--shadowing-db", "4", "--rician-k-db", "6", "--noise-db", "2",
               "--min-success-rate", "0"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "greedy" in text and "shortest" in text and "success" in text
    data = json.loads(js.read_text())
    assert set(data["methods"]) == {"greedy", "shortest"}
    assert data["world"]["fading"] == "rician" and data["world"]["noise_db"] == 2.0
    assert len(data["victims"]) == 4
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("argv", "flag"), [
    (["--victims", "random:0"], "--victims"),
    (["--victims", "grid:3"], "--victims"),
    (["--victims", "random:x"], "--victims"),
    (["--victims", "random:2", "--methods", "greedy,bogus"], "--methods"),
    (["--victims", "random:2", "--methods", "q_policy"], "--policy"),
    (["--victims", "random:2", "--policy", "missing.npz"], "--policy"),
    (["--victims", "random:2", "--noise-db", "-1"], "--noise-db"),
    (["--victims", "random:2", "--oracle-episodes", "0"], "--oracle-episodes"),
    ([], "--policy"),
])
def test_cli_bad_input_exits_2_naming_the_flag(door_file: Path, argv: list[str], flag: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", str(door_file), *argv]) == 2
    assert flag in capsys.readouterr().err
