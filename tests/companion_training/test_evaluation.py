"""Evaluation figures on the hand-checked wall plan, SPL, baselines, and the world's moves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from training_support import HAND_SHORTEST_M

from companion.evaluation import evaluate, spl, summarise
from companion.evaluation.flights import fly_greedy_rss, fly_policy, fly_shortest
from companion.evaluation.metrics import StartFigures
from companion.policy import Policy
from companion.training import SimWorld, TrainConfig, train
from companion.training.trainer import grid_meta
from rf_world.mission import load_mission


def _policy_from_actions(world: SimWorld, actions: dict[int, int]) -> Policy:
    base = train(TrainConfig.from_mission(world.mission, episodes=1), world.mission,
                 world=world).policy
    q = np.zeros_like(base.q)
    for s, a in actions.items():
        q[s, a] = 1.0
    return Policy(q=q, meta=base.meta)


def test_spl_formula() -> None:
    assert spl(True, 10.0, 12.5) == pytest.approx(0.8)
    assert spl(True, 10.0, 10.0) == 1.0
    assert spl(True, 10.0, 9.0) == 1.0  # max(p, l): never above 1
    assert spl(False, 10.0, 10.0) == 0.0
    assert spl(True, math.inf, 3.0) == 0.0


def test_summary_averages_ratio_over_successes_only() -> None:
    def row(success: bool, path: float, short: float) -> StartFigures:
        return StartFigures("q", (0.0, 0.0), (0, 0), success, "found" if success else "budget",
                            1, path, short, path / short if success else None,
                            spl(success, short, path), short, 0, 0, path, 0.0)

    s = summarise("q", [row(True, 12.0, 10.0), row(True, 10.0, 10.0), row(False, 50.0, 10.0)])
    assert s.success_rate == pytest.approx(2 / 3)
    assert s.mean_ratio == pytest.approx(1.1)
    assert s.spl == pytest.approx((10 / 12 + 1.0 + 0.0) / 3)


def test_hand_checked_shortest_path(wall_world: SimWorld) -> None:
    assert wall_world.shortest_m[wall_world.mission_start] == pytest.approx(HAND_SHORTEST_M)
    f = fly_shortest(wall_world, wall_world.mission_start)
    assert f.success and f.steps == 10
    assert f.path_m(wall_world) == pytest.approx(HAND_SHORTEST_M)


def test_policy_along_the_shortest_path_scores_one(wall_world: SimWorld) -> None:
    f = fly_shortest(wall_world, wall_world.mission_start)
    policy = _policy_from_actions(wall_world, dict(zip(f.states, f.actions, strict=False)))
    ev = evaluate(wall_world, policy)
    r = ev.rows["q_policy"][0]
    assert (r.success, r.outcome, r.steps) == (True, "found", 10)
    assert r.path_m == pytest.approx(HAND_SHORTEST_M)
    assert r.shortest_m == pytest.approx(HAND_SHORTEST_M)
    assert r.ratio == pytest.approx(1.0) and r.spl == pytest.approx(1.0)
    assert r.wall_blocks == 0 and r.wall_penetrations == 0
    assert r.flight_time_s == pytest.approx(HAND_SHORTEST_M / wall_world.mission.uav.speed_mps)
    assert ev.to_json()["summary"]["spl"] == pytest.approx(1.0)


def test_detour_ratio_and_wall_blocks(wall_world: SimWorld) -> None:
    spec = wall_world.grid.spec
    st = spec.state
    # (1,1) E-> (2,1) E blocked (wall) ... N N N N to (2,5), E E, SE, S S S: hand-made detour.
    moves = {st(0, 0): 2, st(0, 1): 2}
    policy = _policy_from_actions(wall_world, moves)
    flight = fly_policy(wall_world, policy, wall_world.mission_start, np.random.default_rng(0))
    assert flight.wall_blocks >= 1
    assert flight.states[:2] == (st(0, 0), st(0, 1))
    path = [(0, 1), (1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (3, 4), (2, 4), (1, 4)]
    acts = [0, 0, 0, 0, 2, 2, 3, 4, 4, 4]
    moves = {st(0, 0): 2}
    moves.update({st(*c): a for c, a in zip(path, acts, strict=True)})
    ev = evaluate(wall_world, _policy_from_actions(wall_world, moves), baselines=False)
    r = ev.rows["q_policy"][0]
    want = 1 + 4 + 2 + math.sqrt(2) + 3
    assert r.success and r.path_m == pytest.approx(want)
    assert r.ratio == pytest.approx(want / HAND_SHORTEST_M)
    assert r.spl == pytest.approx(HAND_SHORTEST_M / want)
    assert r.wall_penetrations == 0


def test_greedy_rss_ascent_stops_at_the_wall(wall_world: SimWorld) -> None:
    f = fly_greedy_rss(wall_world, wall_world.mission_start)
    assert f.outcome == "local_max" and not f.success
    iy, ix = divmod(f.states[-1], wall_world.grid.spec.nx)
    assert ix == 1  # x = 2 m, against the wall at x = 3 m


def test_a_policy_going_round_in_circles_is_a_loop(wall_world: SimWorld) -> None:
    st = wall_world.grid.spec.state
    policy = _policy_from_actions(wall_world, {st(0, 0): 0, st(1, 0): 4})
    f = fly_policy(wall_world, policy, wall_world.mission_start, np.random.default_rng(0))
    assert f.outcome == "loop" and f.steps == 2


def test_default_learns_the_optimum_on_the_wall_plan(wall_world: SimWorld,
                                                     directional_world: SimWorld) -> None:
    for world in (wall_world, directional_world):
        m = world.mission
        for starts in ("mission", "random"):
            r = train(TrainConfig.from_mission(m, starts=starts, episodes=400), m, world=world)
            ev = evaluate(world, r.policy, "all" if starts == "random" else "mission",
                          baselines=False)
            s = ev.summaries["q_policy"]
            assert s.success_rate == 1.0, (m.uav.receiver.antenna.pattern, starts)
            assert s.mean_ratio == pytest.approx(1.0)
            assert s.wall_penetrations == 0


@pytest.mark.parametrize("name", ["floorplan1", "floorplan2"])
def test_every_move_of_the_paper_plans_is_flyable(name: str) -> None:
    """Like Gymnasium's taxi test: no transition of the table crosses or touches a wall."""
    m = load_mission(f"missions/{name}.yaml")
    from rf_world.grid import SearchGrid

    grid = SearchGrid(m)
    nxt = grid.next_state
    free = grid.free.reshape(-1)
    s, a = np.nonzero(nxt >= 0)
    t = nxt[s, a]
    assert free[s].all() and free[t].all()
    c = grid.spec.centers().reshape(-1, 2)
    go = grid.geometry.travel_many(c[s], c[t], m.uav.radius_m)
    assert (go >= np.linalg.norm(c[t] - c[s], axis=1) - 1e-9).all()
    assert grid_meta(m).n_states == nxt.shape[0]
