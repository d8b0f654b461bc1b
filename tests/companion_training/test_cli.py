"""`companion train` and `companion eval` end to end on a tiny plan with its real RSS map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from companion.cli import main
from companion.policy import Policy, load_policy, save_policy


@pytest.fixture
def trained_file(mission_file: Path, tmp_path: Path) -> Path:
    out = tmp_path / "q.npz"
    assert main(["train", str(mission_file), "--out", str(out), "--episodes", "400",
                 "--starts", "random", "--no-progress"]) == 0
    return out


def test_train_prints_hyper_parameters_and_writes_policy_and_curve(
        mission_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "p.npz"
    rc = main(["train", str(mission_file), "--out", str(out), "--episodes", "50", "--seed", "3",
               "--algorithm", "paper", "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    for key in ("episodes", "alpha", "gamma", "epsilon_start", "epsilon_decay_episodes",
                "found_bonus", "step_cost_per_m", "reading", "Q-updates"):
        assert key in text
    p = load_policy(out)
    assert (p.meta.episodes, p.meta.seed, p.meta.algorithm) == (50, 3, "paper")
    assert p.meta.hyper["gamma"] == 0.95  # paper: the mission's
    assert out.with_suffix(".curve.png").stat().st_size > 1000


def test_train_help_comes_from_the_config_docstrings(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "reward (dB) subtracted per metre flown" in text
    assert "--step-cost-per-m" in text and "--antenna" in text


def test_eval_json_plot_and_exit_codes(mission_file: Path, trained_file: Path, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    js, png = tmp_path / "e.json", tmp_path / "e.png"
    rc = main(["eval", str(mission_file), "--policy", str(trained_file), "--json", str(js),
               "--plot", str(png)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "q_policy" in out and "greedy_rss" in out and "shortest" in out
    data = json.loads(js.read_text())
    assert set(data["summary"]) >= {"success_rate", "mean_ratio", "spl"}
    row = data["per_start"][0]
    for key in ("success", "steps", "path_m", "shortest_m", "ratio", "spl", "wall_blocks",
                "wall_penetrations", "flight_time_s", "compute_s", "path_xy"):
        assert key in row
    assert data["summary"]["wall_penetrations"] == 0
    assert set(data["methods"]) == {"q_policy", "greedy_rss", "shortest"}
    assert data["summary"]["method"] == "q_policy"
    assert data["methods"]["q_policy"]["per_start"] == data["per_start"]
    assert png.stat().st_size > 1000
    assert main(["eval", str(mission_file), "--policy", str(trained_file), "--starts", "all",
                 "--plot", str(tmp_path / "all.png")]) == 0


def test_eval_exit_1_when_the_search_fails(mission_file: Path, trained_file: Path,
                                           tmp_path: Path) -> None:
    p = load_policy(trained_file)
    q = np.zeros_like(p.q)
    q[:, 4] = 1.0  # always south: pinned against the south wall
    bad = save_policy(tmp_path / "south.npz", Policy(q=q, meta=p.meta))
    assert main(["eval", str(mission_file), "--policy", str(bad), "--no-baselines"]) == 1


def test_eval_exit_2_on_bad_input(mission_file: Path, trained_file: Path, tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x00" * 64)
    assert main(["eval", str(mission_file), "--policy", str(junk)]) == 2
    assert "not a .npz archive" in capsys.readouterr().err
    assert main(["eval", str(mission_file), "--policy", str(tmp_path / "none.npz")]) == 2
    # A policy for the 5 GHz world is refused on the 2.4 GHz mission, naming the difference.
    five = tmp_path / "q5.npz"
    assert main(["train", str(mission_file), "--out", str(five), "--episodes", "20",
                 "--frequency-hz", "5e9", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["eval", str(mission_file), "--policy", str(five)]) == 2
    err = capsys.readouterr().err
    assert "frequency_hz" in err and "trained for something else" in err
    same_world = ["--frequency-hz", "5e9"]
    assert main(["eval", str(mission_file), "--policy", str(five), *same_world]) in (0, 1)
    assert main(["eval", str(mission_file), "--policy", str(trained_file),
                 "--antenna", "directional"]) == 2
    assert main(["eval", "missions/floorplan1.yaml", "--policy", str(trained_file)]) == 2
    bad_mission = tmp_path / "bad.yaml"
    bad_mission.write_text("name: x\nfloorplan: {size_m: [1]}\n", encoding="utf-8")
    assert main(["eval", str(bad_mission), "--policy", str(trained_file)]) == 2
    assert main(["train", str(bad_mission), "--out", str(tmp_path / "x.npz")]) == 2
    assert main(["train", str(mission_file), "--out", str(tmp_path / "x.npz"),
                 "--alpha", "0"]) == 2
