"""The Gymnasium environment: registered, passes Gymnasium's checker, reproducible under
`reset(seed=...)`, draws victims as docs/DESIGN.md section 9.2 says, steps on the training's
transition rules in the evaluation's truth world, keeps the truth out of `info` unless asked,
offers an action mask that keeps a random policy searching, and a small tabular Q policy trained
through it beats a random policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from training_support import _tuplify

from companion.evaluation.truth import TruthWorld
from companion.gym_env import ENV_ID, FOUND, SearchEnv, action_of
from companion.search.api import Choice
from companion.search.factory import make_searcher
from rf_world.errors import MissionError
from rf_world.mission import Mission, parse_mission

PLAN: dict[str, Any] = {
    "name": "two-rooms",
    "floorplan": {"size_m": [12, 10],
                  "walls": [{"from": [6, 0], "to": [6, 10], "thickness_m": 0.2,
                             "material": "concrete"}],
                  "openings": [{"kind": "door", "center": [6, 5], "width_m": 1.2}]},
    "victim": {"position": [10, 8], "antenna": {"pattern": "omni"}},
    "uav": {"start": [1, 1], "receiver": {"antenna": {"pattern": "omni"}}},
    "search": {"max_steps": 60},
    "radio": {"reflections": 1, "shadowing": {"sigma_db": 2.0}, "noise_db": 1.0},
}


@pytest.fixture(scope="module")
def mission() -> Mission:
    """12 m x 10 m, two rooms joined by a door at (6, 5), start (1, 1), grid 1 m."""
    return parse_mission(_tuplify(PLAN), source="<test>")


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("maps")


def make(mission: Mission, cache: Path, victims: str = "random", **kwargs: Any) -> Any:
    return gymnasium.make(ENV_ID, mission=mission, victims=victims, cache_dir=cache, **kwargs)


def test_registered_and_passes_the_checker(mission: Mission, cache: Path) -> None:
    env = make(mission, cache)
    assert isinstance(env.unwrapped, SearchEnv)
    assert env.action_space == gymnasium.spaces.Discrete(9)
    check_env(env.unwrapped, skip_render_check=True)
    # The "module:id" form imports the module itself (Gymnasium 1.x has no plugins).
    again = gymnasium.make(f"companion.gym_env:{ENV_ID}", mission=mission, cache_dir=cache)
    assert isinstance(again.unwrapped, SearchEnv)


def test_same_seed_same_episode(mission: Mission, cache: Path) -> None:
    def episode(seed: int) -> list[Any]:
        env = make(mission, cache, info_truth=True)
        obs, info = env.reset(seed=seed)
        out = [info["victim_xy"], obs["rss_dbm"].tolist()]
        for a in [0, 1, 2, 2, 2, 6, 6, 3, 0, 0]:
            obs, r, *_ = env.step(a)
            out.append((obs["cell"], obs["rss_dbm"].tolist(), obs["blocked"], r))
        return out

    assert episode(3) == episode(3)
    assert episode(3) != episode(4)


def test_random_victims_are_reachable_and_far(mission: Mission, cache: Path) -> None:
    env = make(mission, cache, info_truth=True).unwrapped
    plan = env.plan
    from_start = plan.path_m(np.arange(plan.n_cells) == plan.start_cell)
    seen = set()
    for seed in range(30):
        _, info = env.reset(seed=seed)
        cell = plan.cell_of(*info["victim_xy"])
        seen.add(cell)
        assert plan.free[cell] and from_start[cell] >= 10.0 - 1e-9
    assert len(seen) > 10
    fixed = make(mission, cache, victims="mission", info_truth=True).unwrapped
    assert {fixed.reset(seed=s)[1]["victim_xy"] for s in range(3)} == {(10.0, 8.0)}


def test_steps_follow_the_move_table_and_find_is_judged_on_the_truth(
        mission: Mission, cache: Path) -> None:
    env = make(mission, cache, victims="mission").unwrapped
    nxt = env.plan.next_state
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    blocked = 0
    for _ in range(200):
        a = int(rng.integers(8))
        before = obs["cell"]
        obs, r, term, trunc, info = env.step(a)
        assert nxt[before, info["flown_action"]] == obs["cell"]  # the move table, always
        assert (info["flown_action"] != a) == bool(obs["blocked"]) == (nxt[before, a] < 0)
        blocked += obs["blocked"]
        assert np.isfinite(r) and obs["rss_dbm"][0] >= env.sensitivity_dbm
        if trunc:
            assert info["steps"] == mission.search.max_steps
            obs, _ = env.reset()
    assert blocked > 0
    env.reset(seed=0)
    *_, r, term, _, info = env.step(FOUND)  # at the start: 12 m from the victim
    assert term and info["false_find"] and r == -env.false_find_penalty
    env._cell = env.plan.cell_of(9, 8)  # 1 m from the victim
    *_, r, term, _, info = env.step(FOUND)
    assert term and info["success"] and r == env.found_bonus


TRUTH = {"victim_xy", "distance_m"}


def test_info_holds_no_truth_unless_asked(mission: Mission, cache: Path) -> None:
    env = make(mission, cache)
    _, info = env.reset(seed=5)
    infos = [info]
    rng = np.random.default_rng(5)
    for _ in range(30):
        *_, info = env.step(int(rng.integers(8)))
        infos.append(info)
    infos.append(env.step(FOUND)[-1])
    assert all(not TRUTH & set(i) for i in infos), [sorted(i) for i in infos[:1]]
    assert {"xy", "steps", "path_m", "wall_blocks", "action_mask"} <= set(infos[0])
    told = make(mission, cache, info_truth=True)
    _, info = told.reset(seed=5)
    victim = told.unwrapped.victim_xy
    assert info["victim_xy"] == victim
    assert info["distance_m"] == pytest.approx(np.hypot(*np.subtract(info["xy"], victim)))


def test_rewards_and_finds_come_from_the_evaluations_truth_world(
        mission: Mission, cache: Path) -> None:
    env = make(mission, cache).unwrapped
    obs, _ = env.reset(seed=2)
    world = env.world
    assert isinstance(world, TruthWorld) and world.victim_xy == env.victim_xy
    sens = env.sensitivity_dbm

    def local(cell: int, heading: int) -> float:
        return max(float(world.local_mean_dbm[world.layer(45.0 * heading), cell]), sens)

    cell, heading = obs["cell"], obs["heading"]
    for a in (2, 2, 1, 0, 7):
        obs, r, *_ , info = env.step(a)
        assert r == pytest.approx(local(obs["cell"], obs["heading"]) - local(cell, heading))
        cell, heading = obs["cell"], obs["heading"]
    *_, info = env.step(FOUND)
    assert info["success"] == bool(world.true_found[cell])


def test_the_action_mask_keeps_to_the_plan_and_the_threshold(
        mission: Mission, cache: Path) -> None:
    env = make(mission, cache, victims="mission")
    nxt = env.unwrapped.plan.next_state
    obs, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    env.action_space.seed(0)
    for _ in range(300):
        mask = info["action_mask"]
        assert mask.dtype == np.int8 and mask.shape == (9,)
        assert (mask[:8] == (nxt[obs["cell"]] >= 0)).all()
        reached = not obs["no_signal"] and obs["rss_dbm"][0] >= env.unwrapped.threshold_dbm
        assert mask[FOUND] == reached
        a = env.action_space.sample(mask=mask) if rng.random() < 0.9 else int(rng.integers(8))
        obs, _r, term, trunc, info = env.step(a)
        if a < FOUND and mask[a]:
            assert not obs["blocked"]
        if term or trunc:
            obs, info = env.reset()
    env.reset(seed=1)
    env.unwrapped._cell = env.unwrapped.plan.cell_of(10, 7)
    obs, *_, info = env.step(0)  # north, onto the victim at (10, 8): the threshold is reached
    assert obs["rss_dbm"][0] >= env.unwrapped.threshold_dbm and info["action_mask"][FOUND] == 1


def test_what_a_random_policy_does(mission: Mission, cache: Path) -> None:
    """Uniform random actions end an episode after about 9 steps, mostly with a false find;
    sampled with the mask, a random walk declares only where the threshold is reached."""
    env = make(mission, cache)

    def run(masked: bool, seeds: range) -> tuple[float, float, float]:
        lengths, wins, false = [], 0, 0
        for seed in seeds:
            _, info = env.reset(seed=seed)
            env.action_space.seed(seed)
            done = False
            while not done:
                a = env.action_space.sample(mask=info["action_mask"] if masked else None)
                _, _r, term, trunc, info = env.step(a)
                done = term or trunc
            lengths.append(info["steps"])
            wins += bool(info.get("success"))
            false += bool(info.get("false_find"))
        n = len(seeds)
        return float(np.mean(lengths)), wins / n, false / n

    plain_len, plain_win, plain_false = run(False, range(100))
    masked_len, masked_win, masked_false = run(True, range(100))
    print(f"random: {plain_len:.1f} steps, {plain_win:.0%} found, {plain_false:.0%} false; "
          f"masked: {masked_len:.1f} steps, {masked_win:.0%} found, {masked_false:.0%} false")
    assert 6.0 <= plain_len <= 12.0 and plain_false > 0.8, (plain_len, plain_false)
    assert masked_len > 3 * plain_len and masked_false < plain_false / 4, (
        masked_len, masked_false, plain_false)
    assert masked_win >= plain_win


def test_bad_arguments_are_refused(mission: Mission, cache: Path) -> None:
    with pytest.raises(ValueError, match="victims"):
        SearchEnv(mission=mission, victims="everywhere")  # type: ignore[arg-type]
    no_victim = mission.with_changes(victim={"position": None})
    with pytest.raises(MissionError, match="victim.position"):
        SearchEnv(mission=no_victim, victims="mission")
    assert SearchEnv(mission=no_victim, victims="random", cache_dir=cache).victim_cells.size


def _state(obs: dict[str, Any]) -> int:
    """Cell x 4 dB reading bins: what a small tabular learner can use."""
    b = int(np.clip((obs["rss_dbm"][0] + 60.0) // 4.0, 0, 11))
    return int(obs["cell"]) * 12 + b


def _success(env: Any, policy: Any, seeds: range) -> float:
    wins = 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        done, info = False, {}
        while not done:
            obs, _r, term, trunc, info = env.step(policy(obs, rng))
            done = term or trunc
        wins += bool(info.get("success"))
    return wins / len(seeds)


def test_a_tabular_q_policy_trained_through_the_env_beats_random(
        mission: Mission, cache: Path) -> None:
    env = make(mission, cache)
    q = np.zeros((env.unwrapped.plan.n_cells * 12, 9))
    rng = np.random.default_rng(0)
    episodes = 400
    for ep in range(episodes):
        eps = max(0.05, 1.0 - ep / (0.7 * episodes))
        obs, _ = env.reset(seed=ep)
        s, done = _state(obs), False
        while not done:
            a = int(rng.integers(9)) if rng.random() < eps else int(np.argmax(q[s]))
            obs, r, term, trunc, _ = env.step(a)
            s2 = _state(obs)
            q[s, a] += 0.2 * ((r if term else r + 0.95 * q[s2].max()) - q[s, a])
            s, done = s2, term or trunc
    seeds = range(10_000, 10_100)  # victims and worlds unseen in training
    learned = _success(env, lambda o, _rng: int(np.argmax(q[_state(o)])), seeds)
    random = _success(env, lambda _o, r: int(r.integers(9)), seeds)
    assert learned >= 0.2 and learned > random + 0.15, (learned, random)


def test_a_searcher_drives_the_env_through_the_searcher_contract(mission: Mission,
                                                                 cache: Path) -> None:
    """info["observed"] is the evaluation's and the flight's `Observed`: the descent searcher
    flies episodes of the environment unchanged, and finds the victims it is given."""
    env = make(mission, cache, victims="random").unwrapped
    searcher = make_searcher("descent", mission, plan=env.plan)
    found = 0
    for seed in range(3):
        _obs, info = env.reset(seed=seed)
        searcher.reset(info["observed"].cell, info["observed"].heading_deg,
                       np.random.default_rng(seed))
        term = trunc = False
        while not (term or trunc):
            _obs, _r, term, trunc, info = env.step(action_of(searcher.decide(info["observed"])))
        found += bool(info.get("success"))
    assert found >= 2
    with pytest.raises(ValueError, match="give_up"):
        action_of(Choice("give_up"))
