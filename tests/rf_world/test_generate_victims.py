"""`rf-world generate --victims K`: K phones apart, each findable; K = 1 is the old file."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from rf_world.cli import main
from rf_world.found import require_found
from rf_world.generate import generate
from rf_world.generate.generator import VICTIMS_APART_M
from rf_world.grid import SearchGrid
from rf_world.maps import map_for
from rf_world.mission import load_mission


def test_one_victim_is_the_one_victim_file() -> None:
    one = generate("office", 100)
    assert generate("office", 100, victims=1).text == one.text
    assert "victims:" not in one.text and one.mission.one_victim_form
    assert one.mission.name == "office-s100"


@pytest.mark.parametrize(("kind", "seed", "k"), [("office", 100, 3), ("office", 102, 5)])
def test_k_victims_apart_in_rooms_each_findable(tmp_path: Path, kind: str, seed: int,
                                                k: int) -> None:
    g = generate(kind, seed, victims=k)
    m = g.mission
    assert m.name == f"{kind}-s{seed}-k{k}" and f"--victims {k}" in g.text
    assert m.victim_ids() == tuple(f"phone-{i + 1}" for i in range(k))
    # The first phone is where the one-victim building has its victim.
    assert m.victims[0].position == generate(kind, seed).mission.victim.position
    xy = [v.position for v in m.victims]
    assert all(p is not None for p in xy)
    for a, b in itertools.combinations(xy, 2):
        assert a is not None and b is not None
        assert math.dist(a, b) >= VICTIMS_APART_M
    grid = SearchGrid(m)
    labels = g.building.layout.labels
    for i, p in enumerate(xy):
        assert p is not None
        assert grid.free[grid.spec.cell_of(*p)]
        assert labels[int(np.floor(p[0])), int(np.floor(p[1]))] in g.building.victim_regions
        require_found(m.single_victim(i), map_for(m.single_victim(i), tmp_path / "cache"))
    assert generate(kind, seed, victims=k).text == g.text   # the same seed, the same bytes


def test_the_cli_writes_k_victims_and_refuses_zero(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "gen"
    assert main(["generate", "office", "--seed", "100", "--victims", "3", "--out",
                 str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["office-s100-k3.png", "office-s100-k3.yaml"]
    assert len(load_mission(out / "office-s100-k3.yaml").victims) == 3
    capsys.readouterr()
    assert main(["generate", "office", "--seed", "1", "--victims", "0", "--out",
                 str(tmp_path / "o")]) == 2
    assert "--victims must be >= 1 (got 0)" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
