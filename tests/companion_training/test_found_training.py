"""The found contract in training: the refusal of a mission no cell of which is found, the
sensitivity level in the world's arrays, and the paper reproduction's unchanged thresholds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from training_support import WALL, make_mission, plan_dict

from companion.cli import main
from companion.reproduce.cases import PAPER_RECEIVER, PLANS, load_plan
from companion.training.world import SimWorld
from rf_world.maps import compute_map
from rf_world.radio.freespace import found_threshold_dbm as paper_rule


def test_train_refuses_a_mission_without_found_cells(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("SAR_CACHE_DIR", str(tmp_path / "cache"))
    plan = plan_dict(walls=[WALL], victim=(6, 2))
    plan["search"]["found_threshold_dbm"] = -5.0
    path = tmp_path / "unreachable.yaml"
    path.write_text(yaml.safe_dump(plan), encoding="utf-8")
    out = tmp_path / "q.npz"
    assert main(["train", str(path), "--out", str(out), "--episodes", "20",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "no free cell reaches the found threshold -5.00 dBm" in err
    assert "the best reading is" in err and "x = 6.00 m, y = 2.00 m, heading omni" in err
    assert not out.exists() and not out.with_suffix(".curve.png").exists()


def test_no_signal_reads_as_the_sensitivity_level() -> None:
    m = make_mission(walls=[WALL], victim=(6, 2)).with_changes(
        uav={"receiver": {"sensitivity_dbm": -30.0}})
    rss_map = compute_map(m)
    assert np.isnan(rss_map.rss_dbm).any()
    world = SimWorld.build(m, rss_map)
    assert np.isfinite(world.rss).all() and np.isfinite(world.start_rss).all()
    assert world.rss.min() == -30.0
    np.testing.assert_array_equal(world.found, rss_map.found.reshape(-1))


@pytest.mark.parametrize("plan", PLANS)
def test_paper_cases_keep_the_old_threshold_and_found_cells(plan: str) -> None:
    m = load_plan(plan)
    assert m.uav.receiver.sensitivity_dbm == PAPER_RECEIVER["sensitivity_dbm"]
    old = paper_rule(m.victim.tx_power_dbm, m.victim.frequency_hz, m.search.found_radius_m)
    r = compute_map(m)
    assert r.threshold_dbm == old
    assert not np.isnan(r.rss_dbm).any()  # no sensitivity: a reading everywhere
    np.testing.assert_array_equal(r.found, (r.rss_dbm.max(axis=0) >= old) & r.free)
    assert r.found.any()


def test_sil_refuses_before_starting_anything(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    from companion.sil.command import found_refusal

    monkeypatch.setenv("SAR_CACHE_DIR", str(tmp_path / "cache"))
    m = make_mission(walls=[WALL], victim=(6, 2))
    assert found_refusal(m) is None
    why = found_refusal(m.with_changes(search={"found_threshold_dbm": -5.0}))
    assert why is not None and "-5.00 dBm" in why and "the best reading is" in why
