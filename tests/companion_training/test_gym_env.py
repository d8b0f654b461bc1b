"""The Gymnasium environment: registered, passes Gymnasium's checker, reproducible under
`reset(seed=...)`, draws victims as docs/DESIGN.md section 9.2 says, steps on the training's
transition rules, and a small tabular Q policy trained through it beats a random policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from training_support import _tuplify

from companion.gym_env import ENV_ID, FOUND, SearchEnv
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


def make(mission: Mission, cache: Path, victims: str = "random") -> Any:
    return gymnasium.make(ENV_ID, mission=mission, victims=victims, cache_dir=cache)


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
        env = make(mission, cache)
        obs, info = env.reset(seed=seed)
        out = [info["victim_xy"], obs["rss_dbm"].tolist()]
        for a in [0, 1, 2, 2, 2, 6, 6, 3, 0, 0]:
            obs, r, *_ = env.step(a)
            out.append((obs["cell"], obs["rss_dbm"].tolist(), obs["blocked"], r))
        return out

    assert episode(3) == episode(3)
    assert episode(3) != episode(4)


def test_random_victims_are_reachable_and_far(mission: Mission, cache: Path) -> None:
    env = make(mission, cache).unwrapped
    plan = env.plan
    from_start = plan.path_m(np.arange(plan.n_cells) == plan.start_cell)
    seen = set()
    for seed in range(30):
        _, info = env.reset(seed=seed)
        cell = plan.cell_of(*info["victim_xy"])
        seen.add(cell)
        assert plan.free[cell] and from_start[cell] >= 10.0 - 1e-9
    assert len(seen) > 10
    fixed = make(mission, cache, victims="mission").unwrapped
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
