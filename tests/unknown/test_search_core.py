"""The unknown-victim search core: plan model, paths, belief, training, policy file, CLI."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from testkit import load_bench

from companion.search.api import Observed
from companion.search.factory import make_searcher
from companion.search.features import descent_move, push_reading
from companion.search.levels import found_threshold
from companion.search.model import DIFFUSE_GRID_DB, STEP_DB, diffuse_floor, plan_model_for
from companion.search.paths import all_path_lengths
from companion.search.plan import KnownPlan
from companion.search.training import (
    RandomVictimsConfig,
    load_random_policy,
    save_random_policy,
    train_random_victims,
)
from rf_world.maps import compute_map
from rf_world.mission import Mission, load_mission

ROOT = Path(__file__).resolve().parents[2]


def small_mission() -> Mission:
    """16 m x 12 m: two rooms, a brick wall at x = 8 with a door; omni phone, directional
    receiver."""
    data = yaml.safe_load((ROOT / "missions" / "floorplan2.yaml").read_text())
    data["name"] = "two-rooms"
    data["floorplan"] = {
        "size_m": [16, 12], "wall_height_m": 3.0,
        "outer_walls": {"thickness_m": 0.3, "material": "concrete"},
        "walls": [{"from": [8, 0], "to": [8, 12], "thickness_m": 0.2, "material": "brick"}],
        "openings": [{"kind": "door", "center": [8, 6], "width_m": 1.2}],
    }
    data["victim"]["position"] = [13, 9]
    data["victim"]["antenna"] = {"pattern": "omni"}
    data["uav"]["start"] = [2, 2]
    data["search"] = {"found_radius_m": 2.0, "max_steps": 150}
    data["search"].pop("found_rule", None)
    data["radio"] = {"reflections": 2}
    data.pop("training", None)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "two-rooms.yaml"
        path.write_text(yaml.safe_dump(data))
        return load_mission(path)


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory):
    cache = tmp_path_factory.mktemp("cache")
    mission = small_mission()
    plan = KnownPlan.of(mission)
    model = plan_model_for(mission, cache_dir=cache, plan=plan, workers=1)
    return mission, plan, model, cache


def test_paths_equal_the_plans_dijkstra(world) -> None:
    _m, plan, model, _c = world
    src = model.cand[:5]
    fast = all_path_lengths(plan.next_state, plan.step_m, src)
    for k, s in enumerate(src):
        ref = plan.path_m(np.arange(plan.n_cells) == s)
        both = np.isfinite(ref)
        assert np.array_equal(np.isfinite(fast[k]), both)
        assert np.allclose(fast[k][both], ref[both], atol=1e-4)


def _model_layers(plan: KnownPlan, model, j: int) -> np.ndarray:
    """[H, S] the plan model's dBm (bias removed) for candidate j."""
    got = np.stack([model.pred_dbm(c, h) for c in range(plan.n_cells)
                    for h in range(model.n_headings)]).reshape(plan.n_cells, -1, model.n_cand)
    return got[:, :, j].T - model.bias_db


def _victim_map(mission: Mission, plan: KnownPlan, model, j: int, order: int) -> np.ndarray:
    xy = plan.xy[model.cand[j]]
    ref = compute_map(mission.with_changes(victim={"position": [float(xy[0]), float(xy[1])]},
                                           radio={"reflections": order}))
    return ref.rss_dbm.reshape(ref.rss_dbm.shape[0], -1)


def test_plan_model_is_rf_worlds_order_one_map_with_its_diffuse_floor(world) -> None:
    """The model equals rf_world's order-1 map with the floor added by the textbook formula,
    P_h + 10^(d / 10) max_h P_h in mW, at every heading of a directional receiver."""
    mission, plan, model, cache = world
    d = model.meta["diffuse_db"]
    assert d in DIFFUSE_GRID_DB  # order 2 is not order 1: some floor fits better than none
    j = model.n_cand // 2
    order1 = _victim_map(mission, plan, model, j, 1)
    mw = 10.0 ** (np.nan_to_num(order1, nan=-400.0) / 10.0)
    want = 10.0 * np.log10(mw + 10.0 ** (d / 10.0) * mw.max(axis=0, keepdims=True))
    got = _model_layers(plan, model, j)
    ok = np.isfinite(order1) & (order1 > model.floor_dbm + 1)
    assert ok.sum() > 100 and np.any(want[ok] - order1[ok] > 1.0)  # the floor lifts some
    # two roundings to the code step: the order-1 map, then the floor
    assert np.max(np.abs(got[ok] - want[ok])) <= STEP_DB + 1e-4
    # cached: a second call loads the same arrays
    again = plan_model_for(mission, cache_dir=cache)
    assert np.array_equal(again.pred_u8, model.pred_u8) and again.bias_db == model.bias_db


def test_the_diffuse_floor_fits_a_victim_it_was_not_calibrated_on(world) -> None:
    """Against the mission's own order (2), the calibrated model errs less than order 1 with
    a constant bias, on a victim outside the calibration set."""
    mission, plan, model, _c = world
    calibrated = set(np.random.default_rng(0).choice(model.n_cand, size=6, replace=False))
    j = next(k for k in range(model.n_cand // 3, model.n_cand) if k not in calibrated)
    order2 = _victim_map(mission, plan, model, j, 2)
    order1 = _victim_map(mission, plan, model, j, 1)
    got = _model_layers(plan, model, j)
    ok = np.isfinite(order1) & (order1 > model.floor_dbm + 1) & np.isfinite(order2)

    def rmse(pred: np.ndarray) -> float:
        diff = order2[ok] - pred[ok]
        return float(np.sqrt(np.mean((diff - np.median(diff)) ** 2)))

    assert rmse(got) < rmse(order1) - 0.1


def test_bench_plan_model_finds_the_floor_flattens_the_error_over_heading_gaps(
        world, monkeypatch: pytest.MonkeyPatch) -> None:
    """bench/bench_plan_model.py on the two rooms, world = our engine at the mission's order:
    every compared cell falls in one gap bin, and the plan model errs less than order 1 with a
    constant bias, over all cells and in its worst bin."""
    import argparse

    mission, _plan, _model, cache = world
    monkeypatch.setenv("SAR_CACHE_DIR", str(cache))
    bench = load_bench("bench_plan_model")
    out = bench.bench_plan(mission, argparse.Namespace(victims=3, seed=0, engines=["fast"],
                                                       orders=["mission"]))
    fast = out["engines"]["fast"]
    assert sum(b["order 1"]["n"] for b in fast["bins"]) == fast["all"]["order 1"]["n"] > 100
    assert fast["all"]["plan model"]["rmse_db"] < fast["all"]["no floor"]["rmse_db"]
    worst = max(abs(b["no floor"]["mean_db"]) for b in fast["bins"] if b["order 1"]["n"])
    assert max(abs(b["plan model"]["mean_db"]) for b in fast["bins"]
               if b["order 1"]["n"]) < worst


def test_diffuse_floor_of_none_is_no_change_and_no_signal_stays_where_all_headings_are() -> None:
    codes = np.array([[[0, 60], [0, 100]], [[0, 0], [0, 0]]], dtype=np.uint8)  # [S2, H2, V2]
    assert diffuse_floor(codes, -110.0, None) is codes
    out = diffuse_floor(codes, -110.0, -20.0)
    assert np.all(out[:, :, 0] == 0) and np.all(out[1] == 0)  # nothing heard anywhere
    # heading 0 of victim 1: 40 codes (20 dB) under heading 1, at the floor: +10 log10(2) = 3 dB
    assert out[0, 0, 1] == 60 + 6 and out[0, 1, 1] == 100


@pytest.mark.parametrize("kind", ["sa_infotaxis", "descent"])
def test_the_belief_concentrates_on_the_victim_it_hears(world, kind: str) -> None:
    mission, plan, model, _c = world
    s = make_searcher(kind, mission, plan=plan, cache_dir=str(world[3]))
    v = model.n_cand - 3
    cell = plan.start_cell
    s.reset(cell, 0.0, np.random.default_rng(0))
    heading = 0
    for _ in range(80):
        z = float(model.pred_dbm(cell, heading)[v])
        ch = s.decide(Observed(cell, heading * 45.0, z))
        if ch.kind != "move":
            break
        cell = int(plan.next_state[cell, ch.action])
        heading = ch.action
    assert ch.kind == "found"
    d = np.hypot(*(plan.xy[cell] - plan.xy[model.cand[v]]))
    assert d <= mission.search.found_radius_m


def test_training_is_deterministic_and_the_policy_finds_victims(world, tmp_path: Path) -> None:
    mission, plan, model, cache = world
    cfg = RandomVictimsConfig(episodes=400, seed=3)
    a = train_random_victims([mission], cfg, cache_dir=str(cache), progress=False)
    b = train_random_victims([mission], cfg, cache_dir=str(cache), progress=False)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.outcomes, b.outcomes)
    assert a.meta["victims"] == "random" and a.q.shape == (108, 8)
    path = save_random_policy(a, tmp_path / "g.npz")
    searcher = make_searcher("q", mission, policy=path, plan=plan, cache_dir=str(cache))
    found = 0
    rng = np.random.default_rng(7)
    victims = model.cand[model.dist_m[:, plan.start_cell] >= 10]
    for v in rng.choice(victims, size=6, replace=False):
        j = model.cand_index[v]
        cell = plan.start_cell
        searcher.reset(cell, 0.0, rng)
        obs = Observed(cell, 0.0, float(model.pred_dbm(cell, 0)[j]))
        for _ in range(mission.search.max_steps):
            ch = searcher.decide(obs)
            if ch.kind != "move":
                break
            cell = int(plan.next_state[cell, ch.action])
            obs = Observed(cell, ch.action * 45.0, float(model.pred_dbm(cell, ch.action)[j]))
        near = np.hypot(*(plan.xy[cell] - plan.xy[v])) <= mission.search.found_radius_m
        found += ch.kind == "found" and near
    assert found >= 5


def test_a_random_victims_policy_is_refused_for_another_band(world, tmp_path: Path) -> None:
    mission, _plan, _model, cache = world
    pol = train_random_victims([mission], RandomVictimsConfig(episodes=50),
                               cache_dir=str(cache), progress=False)
    path = save_random_policy(pol, tmp_path / "g.npz")
    load_random_policy(path, mission)  # the same receiver: fine
    other = mission.with_changes(victim={"frequency_hz": 5e9})
    with pytest.raises(ValueError, match="frequency_hz"):
        load_random_policy(path, other)
    # another victim position is not a reason to refuse
    load_random_policy(path, mission.with_changes(victim={"position": [3.0, 9.0]}))


def test_threshold_of_the_searchers_is_the_ring_rule() -> None:
    m = small_mission()
    assert found_threshold(m) < -20
    assert found_threshold(m.with_changes(search={"found_threshold_dbm": -30.0})) == -30.0


def test_train_cli_random_victims(tmp_path: Path) -> None:
    mpath = tmp_path / "two-rooms.yaml"
    mpath.write_text(yaml.safe_dump(small_mission().model_dump(mode="json", exclude_none=True)))
    env = {"SAR_CACHE_DIR": str(tmp_path / "cache"), "PATH": str(Path(sys.executable).parent)}
    exe = str(Path(sys.executable).parent / "companion")
    out = tmp_path / "g.npz"
    r = subprocess.run([exe, "train", str(mpath), "--victims", "random", "--episodes", "60",
                        "--out", str(out), "--no-progress"], capture_output=True, text=True,
                       env={**env, "HOME": str(tmp_path)}, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.exists() and out.with_suffix(".curve.png").read_bytes()[:4] == b"\x89PNG"
    printed = {line.split()[0] for line in r.stdout.splitlines() if line.startswith("  ")}
    assert set(RandomVictimsConfig().to_meta()) <= printed  # every setting, before training
    bad = subprocess.run([exe, "train", str(mpath), "--victims", "random", "--alpha", "0.3"],
                         capture_output=True, text=True, env={**env, "HOME": str(tmp_path)},
                         timeout=120)
    assert bad.returncode == 2 and "--alpha" in bad.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    none = subprocess.run([exe, "train", str(empty), "--victims", "random"],
                          capture_output=True, text=True, env={**env, "HOME": str(tmp_path)},
                          timeout=120)
    assert none.returncode == 2 and "no *.yaml" in none.stderr


def test_the_training_settings_key_is_the_same_for_equal_settings() -> None:
    """sil caches its random-victims policy by these settings: two equal configurations (two
    runs) must give the same key, whatever the objects' identities."""
    import json

    a, b = RandomVictimsConfig(), RandomVictimsConfig()
    assert json.dumps(a.to_meta(), sort_keys=True) == json.dumps(b.to_meta(), sort_keys=True)
    other = RandomVictimsConfig(episodes=a.episodes + 1)
    assert json.dumps(other.to_meta(), sort_keys=True) != json.dumps(a.to_meta(), sort_keys=True)


def test_descent_move_is_the_least_expected_distance(world) -> None:
    """The numba descent direction against the formula with numpy: the allowed move (or
    staying) whose cell minimises sum_v p_v^beta d(v, cell) over the hypotheses kept."""
    _m, plan, model, _c = world
    rng = np.random.default_rng(11)
    dist = model.dist_m
    seen = set()
    for k in range(200):
        beta = float(rng.choice([1.0, 2.0, 4.0]))
        cell = int(rng.choice(model.cand))
        logw = -rng.exponential(8.0, model.n_cand)
        if k % 2:  # a posterior centred on the drone's cell, give or take
            logw = -0.5 * (np.minimum(dist[:, cell], 1e4) / 1.5) ** 2 + logw / 8
        logw -= logw.max()
        got = descent_move(logw, beta, dist, plan.next_state, cell)
        lw = beta * logw
        w = np.where(lw >= -30.0, np.exp(lw), 0.0)
        cells = [cell] + [int(t) for t in plan.next_state[cell] if t >= 0]
        cost = {c: float(w @ np.minimum(dist[:, c].astype(np.float64), 1e4)) for c in cells}
        want_cost = min(cost.values())
        got_cell = cell if got == 8 else int(plan.next_state[cell, got])
        assert got == 8 or plan.next_state[cell, got] >= 0
        assert cost[got_cell] <= want_cost * (1 + 1e-6)
        seen.add(got == 8)
    assert seen == {True, False}  # both "here" and moves were exercised


def test_push_reading_keeps_the_strongest_of_the_last_few() -> None:
    recent = np.full(3, np.nan)
    got = [push_reading(recent, z) for z in (np.nan, -40.0, -30.0, np.nan, -45.0, np.nan,
                                             np.nan, np.nan)]
    want = [np.nan, -40.0, -30.0, -30.0, -30.0, -45.0, -45.0, np.nan]
    assert np.array_equal(np.array(got), np.array(want), equal_nan=True)


def test_the_mission_is_compiled_once_on_the_searchers_path(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """Followed from the flight's searcher builder (a cold cache: the plan model is built), the
    mission goes through each module about once: compiled once and handed on whole or as
    parts (bench/mission_path.py; before the compiled mission: 48 stays in 9 modules, 39
    returns on this plan)."""
    from testkit import load_bench

    mpath = tmp_path / "two-rooms.yaml"
    mpath.write_text(yaml.safe_dump(small_mission().model_dump(mode="json", exclude_none=True)))
    monkeypatch.setenv("SAR_CACHE_DIR", str(tmp_path / "cache"))
    out = load_bench("mission_path").trace_build(str(mpath), "descent")
    assert out["calls"] > 0 and out["stays"] >= out["modules"] > 3
    assert out["returns"] <= 3, out["path"]
