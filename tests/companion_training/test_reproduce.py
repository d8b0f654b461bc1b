"""The reproduce report's building blocks (the full report is `companion reproduce`)."""

from __future__ import annotations

import argparse
import math

from companion import reproduce
from companion.training import SimWorld


def test_paper_figures_and_the_step_length_inconsistency() -> None:
    t2 = reproduce.PAPER["II"]
    assert (t2["path_m"], t2["steps"]) == (111.34, 43)
    # 2.59 m per step: longer than a diagonal step of the 1 m grid.
    assert t2["path_m"] / t2["steps"] > math.sqrt(2)
    t6 = reproduce.PAPER["VI-directional"]
    assert math.dist(t6["start"], t6["target"]) > t6["path_m"]  # shorter than the straight line


def test_case_trains_and_flies(wall_world: SimWorld) -> None:
    cache = {wall_world.mission.sha256: wall_world}
    c = reproduce.run_case("t", wall_world.mission, "default", cache, episodes=300)
    assert c.success and c.penetrations == 0 and c.ratio is not None and c.ratio < 1.0001
    assert c.episodes == 300 and c.result.config.epsilon_decay_episodes == 200  # shape kept


def test_cli_wiring() -> None:
    p = argparse.ArgumentParser()
    reproduce.configure(p)
    args = p.parse_args(["--out", "x", "--seeds", "1"])
    assert (args.out, args.seeds) == ("x", 1)
    labels = [label for _, label, _ in reproduce.VARIANTS]
    assert len(labels) == len(set(labels))


def test_report_names_the_command_run() -> None:
    """The report's header gives the command that wrote it, whatever --out and --seeds were:
    parsed back by the command line, it asks for the same report."""
    import shlex
    from pathlib import Path

    from companion.reproduce.report import command_line

    text = command_line(Path("out dir/rep"), 2)
    words = shlex.split(text)
    assert words[:2] == ["companion", "reproduce"]
    p = argparse.ArgumentParser()
    reproduce.configure(p)
    args = p.parse_args(words[2:])
    assert (Path(args.out), args.seeds) == (Path("out dir/rep"), 2)
