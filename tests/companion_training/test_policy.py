"""q.npz: round trip, validation, refusal of a policy trained for something else."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from companion import policy as pol
from companion.policy import (
    GridMeta,
    Observation,
    Policy,
    PolicyError,
    PolicyExpectation,
    load_policy,
    save_policy,
)
from companion.training import TrainConfig, expectation_for, train
from companion.training.trainer import grid_meta
from rf_world.grid import GridSpec
from rf_world.mission import load_mission
from sar_common.actions import ACTION_DXDY, ACTION_NAMES, HEADINGS_DEG


@pytest.fixture
def trained(wall_world):  # type: ignore[no-untyped-def]
    m = wall_world.mission
    return train(TrainConfig.from_mission(m, episodes=100), m, world=wall_world).policy


def test_policy_module_does_not_import_rf_world() -> None:
    import subprocess
    import sys

    code = ("import sys, companion.policy; "
            "sys.exit(1 if any(m.startswith('rf_world') for m in sys.modules) else 0)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_round_trip(tmp_path: Path, trained: Policy, wall_mission) -> None:  # type: ignore[no-untyped-def]
    path = save_policy(tmp_path / "q.npz", trained)
    back = load_policy(path, expect=expectation_for(wall_mission))
    assert back.q.dtype == np.float32 and np.array_equal(back.q, trained.q)
    assert back.meta == trained.meta
    meta = json.loads(str(np.load(path)["meta"]))
    for key in ("format_version", "encoder", "grid", "actions", "mission", "antenna",
                "frequency_hz", "threshold_dbm", "hyper", "episodes", "seed", "train_wall_s",
                "algorithm"):
        assert key in meta
    assert meta["mission"]["sha256"] == wall_mission.sha256
    assert meta["actions"] == {"names": list(ACTION_NAMES), "headings_deg": list(HEADINGS_DEG),
                               "dxdy": [list(d) for d in ACTION_DXDY]}  # the shared table
    assert meta["hyper"]["alpha"] == 1.0 and meta["hyper"]["found_bonus"] == 100.0


def test_cell_encoder_matches_grid_spec(trained: Policy, wall_mission) -> None:  # type: ignore[no-untyped-def]
    spec = GridSpec.for_mission(wall_mission)
    rng = np.random.default_rng(0)
    enc = trained.encoder
    g = trained.grid
    for x, y in rng.uniform(-1, 11, size=(500, 2)):
        iy, ix = spec.cell_of(x, y)
        north, east = g.ned_of_plan(x, y)
        assert enc.encode(Observation(north_m=north, east_m=east)) == spec.state(iy, ix)
    # The take-off point is NED (0, 0) and a cell centre.
    start = enc.encode(Observation(0.0, 0.0))
    assert g.center_plan(start) == tuple(wall_mission.uav.start)
    assert g.target_ned(start, 2) == (0.0, 1.0)  # one step east


def test_act_is_greedy_lowest_index_on_ties_and_honours_exclusions() -> None:
    g = GridMeta(0.0, 0.0, 1.0, 2, 1, 0.0, 0.0)
    meta = pol.PolicyMeta(encoder="cell", grid=g, mission_name="m", mission_sha256="0" * 64,
                          antenna="omni", frequency_hz=2.4e9, threshold_dbm=-21.0,
                          algorithm="paper", episodes=1, seed=0)
    q = np.zeros((2, 8), np.float32)
    q[0, 3] = q[0, 5] = 2.0
    p = Policy(q, meta)
    assert p.act(0) == 3 and p.act(1) == 0
    assert p.act(0, exclude=[3]) == 5
    with pytest.raises(PolicyError):
        p.act(0, exclude=range(8))
    with pytest.raises(PolicyError):
        p.act(2)


def test_refuses_another_mission_grid_or_encoder(tmp_path: Path, trained: Policy,
                                                 wall_mission) -> None:  # type: ignore[no-untyped-def]
    path = save_policy(tmp_path / "q.npz", trained)
    other = wall_mission.with_changes(victim={"frequency_hz": 5e9})
    with pytest.raises(PolicyError) as err:
        load_policy(path, expect=expectation_for(other))
    assert "frequency_hz" in str(err.value) and "sha256" in str(err.value)
    moved = wall_mission.with_changes(uav={"start": (2.5, 1.5)})
    with pytest.raises(PolicyError) as err:
        load_policy(path, expect=expectation_for(moved))
    assert "grid.origin_x" in str(err.value)
    with pytest.raises(PolicyError) as err:
        load_policy(path, expect=PolicyExpectation(encoder="rss_history"))
    assert "encoder" in str(err.value)
    plan1 = load_mission("missions/floorplan1.yaml")
    with pytest.raises(PolicyError) as err:
        load_policy(path, expect=expectation_for(plan1))
    assert "'tiny'" in str(err.value) and "floorplan1" in str(err.value)
    assert grid_meta(plan1).n_states == 99 * 49


def _rewrite(path: Path, **members: np.ndarray) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, **members)


def test_damaged_and_foreign_files_are_clear_errors(tmp_path: Path, trained: Policy) -> None:
    good = save_policy(tmp_path / "q.npz", trained)
    meta = json.loads(trained.meta.to_json())
    cases = {}
    (tmp_path / "junk.npz").write_bytes(b"not a zip at all")
    cases["junk.npz"] = "not a .npz archive"
    truncated = tmp_path / "cut.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    cases["cut.npz"] = "npz"
    _rewrap = tmp_path / "foreign.npz"
    _rewrite(_rewrap, weights=np.zeros(3))
    cases["foreign.npz"] = "members"
    _rewrite(tmp_path / "dtype.npz", q=trained.q.astype(np.float64),
             meta=np.array(json.dumps(meta)))
    cases["dtype.npz"] = "float32"
    _rewrite(tmp_path / "shape.npz", q=trained.q[:-1], meta=np.array(json.dumps(meta)))
    cases["shape.npz"] = "does not match the grid"
    bad_q = trained.q.copy()
    bad_q[0, 0] = np.nan
    _rewrite(tmp_path / "nan.npz", q=bad_q, meta=np.array(json.dumps(meta)))
    cases["nan.npz"] = "NaN"
    _rewrite(tmp_path / "notjson.npz", q=trained.q, meta=np.array("{broken"))
    cases["notjson.npz"] = "JSON"
    for key, value, expect in (("format", "something-else", "format"),
                               ("format_version", 99, "format_version"),
                               ("encoder", "nope", "encoder")):
        m = dict(meta, **{key: value})
        _rewrite(tmp_path / f"{key}.npz", q=trained.q, meta=np.array(json.dumps(m)))
        cases[f"{key}.npz"] = expect
    m = dict(meta, actions=dict(meta["actions"], names=list(reversed(ACTION_NAMES))))
    _rewrite(tmp_path / "actions.npz", q=trained.q, meta=np.array(json.dumps(m)))
    cases["actions.npz"] = "action table"
    m = dict(meta, grid={k: v for k, v in meta["grid"].items() if k != "spacing_m"})
    _rewrite(tmp_path / "grid.npz", q=trained.q, meta=np.array(json.dumps(m)))
    cases["grid.npz"] = "grid.spacing_m"
    for name, needle in cases.items():
        with pytest.raises(PolicyError) as err:
            load_policy(tmp_path / name)
        assert str(tmp_path / name) in str(err.value)
        assert needle in str(err.value), (name, str(err.value))
    with pytest.raises(PolicyError, match="no such policy file"):
        load_policy(tmp_path / "missing.npz")
    assert zipfile.is_zipfile(good)
