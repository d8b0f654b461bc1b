"""The found contract (docs/DESIGN.md sections 3 and 4): the threshold rules, the override, the
receiver's sensitivity in maps, an optional victim position and the no-found-cell refusal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from rf_support import small_mission

from rf_world import NoFoundCellError, require_found
from rf_world.cli import main as rf_world_main
from rf_world.errors import MissionError
from rf_world.maps import compute_map, plot_heatmap
from rf_world.mission import Mission, load_mission, parse_mission
from rf_world.radio import found_threshold_dbm, fspl_db
from rf_world.radio.freespace import found_threshold_dbm as paper_rule


def omni(m: Mission, **victim: object) -> Mission:
    return m.with_changes(victim={"antenna": {"pattern": "omni"}, **victim},
                          uav={"receiver": {"antenna": {"pattern": "omni"}}})


def test_ring_rule_closed_forms() -> None:
    m = omni(small_mission(), height_m=1.5)  # equal heights (the drone flies at 1.5 m)
    assert found_threshold_dbm(m) == pytest.approx(25.0 - float(fspl_db(2.0, 2.4e9)), abs=1e-9)
    assert found_threshold_dbm(m) == pytest.approx(-21.07, abs=0.01)
    m5 = m.with_changes(victim={"frequency_hz": 5e9})
    assert found_threshold_dbm(m5) == pytest.approx(-27.4, abs=0.05)
    # Height difference: the 3-D distance at 2 m horizontal, omni.
    low = omni(small_mission(), height_m=0.5)
    want = 25.0 - float(fspl_db(np.hypot(2.0, 1.0), 2.4e9))
    assert found_threshold_dbm(low) == pytest.approx(want, abs=1e-9)


def test_height_difference_and_directional_receiver_lower_the_threshold() -> None:
    level = omni(small_mission(), height_m=1.5)
    low = omni(small_mission(), height_m=0.5)
    low_dir = low.with_changes(uav={"receiver": {"antenna": {"pattern": "directional"}}})
    t_level, t_low, t_dir = (found_threshold_dbm(m) for m in (level, low, low_dir))
    assert t_dir < t_low < t_level
    # The directional receiver's best heading faces the victim: only the elevation costs.
    zen_off = np.degrees(np.arctan2(1.0, 2.0))
    assert t_dir == pytest.approx(t_low - 12.0 * (zen_off / 65.0) ** 2, abs=1e-9)
    # A directional victim: the median over the ring, below the peak.
    d_tx = low_dir.with_changes(victim={"antenna": {"pattern": "directional",
                                                    "boresight_deg": 90.0}})
    assert found_threshold_dbm(d_tx) < t_dir


def test_paper_rule_and_override() -> None:
    m = small_mission(uav={"receiver": {"antenna": {"pattern": "directional"}}},
                      victim={"height_m": 0.5})
    paper = m.with_changes(search={"found_rule": "paper"})
    assert found_threshold_dbm(paper) == paper_rule(25.0, 2.4e9, 2.0)
    over = paper.with_changes(search={"found_threshold_dbm": -33.5})
    assert found_threshold_dbm(over) == -33.5
    assert compute_map(over).threshold_dbm == -33.5


CORRIDOR_ROOMS = {
    "name": "corridor-rooms",
    "floorplan": {"size_m": (16.0, 10.0), "wall_height_m": 3.0, "walls": (
        {"from": (0.0, 4.0), "to": (16.0, 4.0), "thickness_m": 0.2, "material": "brick"},
        {"from": (0.0, 6.0), "to": (16.0, 6.0), "thickness_m": 0.2, "material": "brick"},
        {"from": (8.0, 6.0), "to": (8.0, 10.0), "thickness_m": 0.2, "material": "brick"}),
        "openings": ({"kind": "door", "center": (12.0, 6.0), "width_m": 1.0},
                     {"kind": "door", "center": (4.0, 4.0), "width_m": 1.0})},
    "victim": {"position": (12.0, 8.0), "height_m": 0.5,
               "antenna": {"pattern": "omni"}},
    "uav": {"start": (2.0, 5.0), "altitude_m": 1.5,
            "receiver": {"antenna": {"pattern": "directional"}}},
}


def test_corridor_and_rooms_victim_low_has_found_cells() -> None:
    m = parse_mission(CORRIDOR_ROOMS, source="<test>")
    r = compute_map(m)
    assert r.threshold_dbm == found_threshold_dbm(m) < paper_rule(25.0, 2.4e9, 2.0)
    assert r.found.any()
    xx, yy = np.meshgrid(r.x_m, r.y_m)
    assert np.all(np.hypot(xx - 12.0, yy - 8.0)[r.found] <= 2.0 + 1e-9)
    require_found(m, r)  # no refusal
    # The paper's rule (equal heights, omni) is out of reach with a low victim: refused.
    paper_m = m.with_changes(search={"found_rule": "paper"})
    paper = compute_map(paper_m)
    assert not paper.found.any()
    with pytest.raises(NoFoundCellError):
        require_found(paper_m, paper)


def test_below_sensitivity_is_nan_and_drawn_as_no_signal(tmp_path: Path) -> None:
    m = small_mission(uav={"receiver": {"sensitivity_dbm": -35.0}})
    r = compute_map(m)
    plain = compute_map(m.with_changes(uav={"receiver": {"sensitivity_dbm": -300.0}}))
    weak = plain.rss_dbm < -35.0
    assert weak.any() and (~weak).any()
    assert np.all(np.isnan(r.rss_dbm[weak]))
    np.testing.assert_array_equal(r.rss_dbm[~weak], plain.rss_dbm[~weak])
    np.testing.assert_array_equal(r.found, plain.found)
    assert r.meta["sensitivity_dbm"] == -35.0
    assert plot_heatmap(m, r, tmp_path / "h.png").stat().st_size > 1000


def test_no_found_cell_is_refused_with_the_best_reading_and_where() -> None:
    m = small_mission(search={"found_threshold_dbm": -5.0})
    r = compute_map(m)
    assert not r.found.any()
    with pytest.raises(NoFoundCellError) as err:
        require_found(m, r)
    e = err.value
    best = np.where(r.free, r.rss_dbm[0], np.nan)
    iy, ix = np.unravel_index(int(np.nanargmax(best)), best.shape)
    assert e.best_dbm == pytest.approx(float(best[iy, ix]))
    assert (e.x_m, e.y_m, e.heading) == (r.x_m[ix], r.y_m[iy], "omni")
    assert abs(e.x_m - 14.0) <= 0.5 and abs(e.y_m - 11.0) <= 0.5
    text = str(e)
    assert "-5.00 dBm" in text and f"{e.best_dbm:.2f} dBm" in text and "heading omni" in text


def test_victim_position_is_optional(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                     ) -> None:
    data = small_mission().model_dump(mode="json", by_alias=True)
    del data["victim"]["position"]
    path = tmp_path / "novictim.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    m = load_mission(path)
    assert m.victim.position is None
    with pytest.raises(MissionError, match=r"no victim.position.*--victim X,Y"):
        m.victim_xy()
    placed = m.with_victim((14.0, 11.0))
    assert placed.victim_xy() == (14.0, 11.0)
    with pytest.raises(MissionError, match="victim.position"):
        m.with_victim((30.0, 5.0))  # outside the 20 m x 16 m plan
    assert rf_world_main(["map", str(path), "--out", str(tmp_path / "out"),
                          "--cache-dir", str(tmp_path / "cache"), "--no-progress"]) == 2
    assert "victim.position" in capsys.readouterr().err
