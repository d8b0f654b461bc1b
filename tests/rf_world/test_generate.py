"""`rf-world generate`: valid, connected, realistic buildings; the same seed, the same bytes."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest

from rf_world.cli import main
from rf_world.generate import KINDS, Generated, generate, write_buildings
from rf_world.generate.common import REFLECTIONS
from rf_world.generate.generator import MAX_FREE_CELLS
from rf_world.geometry import FloorPlanGeometry, find_host_wall
from rf_world.grid import HEADINGS_DEG, SearchGrid
from rf_world.mission import Mission, load_mission
from rf_world.radio.scene import RadioScene

SEEDS = (0, 1)
SIZES = {"office": ((30, 45), (20, 30)), "hospital": ((40, 60), (25, 35)),
         "warehouse": ((30, 50), (25, 40))}


@pytest.fixture(scope="module")
def built() -> dict[tuple[str, int], Generated]:
    return {(k, s): generate(k, s) for k in KINDS for s in SEEDS}


def _reachable(grid: SearchGrid, start: tuple[int, int]) -> np.ndarray:
    """Cells reached from `start` over the move table, breadth first (independent of the
    generator's own check, which uses shortest paths)."""
    nxt = grid.next_state
    seen = np.zeros(nxt.shape[0], dtype=bool)
    s0 = grid.spec.state(*start)
    seen[s0] = True
    todo = deque([s0])
    while todo:
        for t in nxt[todo.popleft()]:
            if t >= 0 and not seen[t]:
                seen[t] = True
                todo.append(int(t))
    return seen.reshape(grid.spec.shape)


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_free_cell_is_reachable_from_the_start(
        built: dict[tuple[str, int], Generated], kind: str) -> None:
    for seed in SEEDS:
        m = built[kind, seed].mission
        grid = built[kind, seed].grid  # built for the mission as written (start, walls)
        assert grid.mission.floorplan == m.floorplan and grid.mission.uav == m.uav
        free = grid.free
        assert 200 < free.sum() <= MAX_FREE_CELLS, (kind, seed)
        seen = _reachable(grid, grid.spec.cell_of(*m.uav.start))
        assert (seen == free).all(), f"{kind} seed {seed}: {(free & ~seen).sum()} cut off"
        assert free[grid.spec.cell_of(*m.victim.position)]


def test_seeds_vary_the_layout(built: dict[tuple[str, int], Generated]) -> None:
    texts = {g.text for g in built.values()}
    assert len(texts) == len(built)
    sizes = {g.mission.floorplan.size_m for g in built.values()}
    assert len(sizes) > 3


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_buildings_are_made_as_real_ones(built: dict[tuple[str, int], Generated],
                                         kind: str) -> None:
    for seed in SEEDS:
        g = built[kind, seed]
        m = g.mission
        fp = m.floorplan
        (wlo, whi), (hlo, hhi) = SIZES[kind]
        assert wlo <= fp.size_m[0] <= whi and hlo <= fp.size_m[1] <= hhi
        assert m.name == f"{kind}-s{seed}"
        assert fp.outer_walls.material in ("concrete", "brick")
        assert 0.25 <= fp.outer_walls.thickness_m <= 0.35
        for wall in fp.walls:
            if wall.material == "wood":  # racks
                assert kind == "warehouse" and wall.thickness_m in (1.1, 2.1)
            else:
                assert wall.material in ("brick", "plasterboard", "concrete")
                assert 0.1 <= wall.thickness_m <= 0.2
        doors = [op for op in fp.openings if op.kind == "door"]
        windows = [op for op in fp.openings if op.kind == "window"]
        assert windows and all(op.material == "glass" for op in windows)
        assert all(find_host_wall(fp, op) in range(4) for op in windows)  # outer walls
        inner = [op for op in doors if find_host_wall(fp, op) not in range(4)]
        assert all(0.9 <= op.width_m <= 1.4 and op.material == "wood" for op in inner)
        if kind == "hospital":
            assert max(op.width_m for op in inner) >= 1.2  # ward doors take a bed
        # A door into every room: each closed region of the layout has one.
        lay = g.building.layout
        doored = set().union(*lay.doors_between)
        closed = {i for i, r in enumerate(lay.regions) if not r.open}
        assert closed <= doored, kind
        assert m.victim.frequency_hz == 2.4e9 and m.victim.tx_power_dbm == 25
        assert m.victim.antenna.pattern == "omni"
        assert m.uav.receiver.antenna.pattern == "directional"
        assert m.radio.reflections == REFLECTIONS[kind] and m.search.max_steps == 400
        start_region = lay.labels[int(m.uav.start[0]), int(m.uav.start[1])]
        assert lay.regions[start_region].open  # a corridor, lobby or hall, by the entrance


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_some_cell_reaches_the_found_threshold(built: dict[tuple[str, int], Generated],
                                               kind: str) -> None:
    """The cells around the victim, with the full model (order 2), as `rf-world map` sees them."""
    m: Mission = built[kind, 0].mission
    grid = built[kind, 0].grid
    c = grid.spec.centers()
    near = grid.free & (np.hypot(c[..., 0] - m.victim.position[0],
                                 c[..., 1] - m.victim.position[1]) <= 2.5)
    pts = c[near]
    scene = RadioScene(m)
    rss = scene.local_mean_dbm(np.column_stack([pts, np.full(len(pts), m.uav.altitude_m)]),
                               HEADINGS_DEG[None, :])
    assert rss.max() >= scene.threshold_dbm


def test_the_cli_writes_count_buildings_and_the_same_seed_gives_the_same_bytes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "gen"
    assert main(["generate", "warehouse", "--seed", "40", "--count", "2", "--out",
                 str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["warehouse-s40.png", "warehouse-s40.yaml", "warehouse-s41.png",
                     "warehouse-s41.yaml"]
    assert str(out / "warehouse-s40.yaml") in capsys.readouterr().out
    m = load_mission(out / "warehouse-s41.yaml")
    assert m.name == "warehouse-s41"
    assert (out / "warehouse-s40.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = write_buildings("warehouse", 41, 1, tmp_path / "again")
    assert [p.name for p in again] == ["warehouse-s41.yaml", "warehouse-s41.png"]
    for p in again:  # mission and picture, byte for byte
        assert p.read_bytes() == (out / p.name).read_bytes(), p.name
    # The racks are slabs of wood the radio sees.
    panels = FloorPlanGeometry(m.floorplan).panels()
    assert (panels.thickness_m > 1.0).any()


def test_an_unknown_kind_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as raised:
        main(["generate", "castle", "--seed", "1", "--out", str(tmp_path / "o")])
    assert raised.value.code == 2
    assert "invalid choice: 'castle'" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--seed", "1", "--count", "-2"], "--count must be >= 1 (got -2)"),
    (["--seed", "1", "--count", "0"], "--count must be >= 1 (got 0)"),
    (["--seed", "-1"], "--seed must be >= 0 (got -1)"),
])
def test_bad_numbers_exit_2_with_a_message(tmp_path: Path, args: list[str], message: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["generate", "office", *args, "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_an_unwritable_out_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["generate", "office", "--seed", "1", "--out", str(blocker / "sub")]) == 2
    assert f"--out {blocker / 'sub'}: cannot write there" in capsys.readouterr().err
    assert main(["generate", "office", "--seed", "1", "--out", str(blocker)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_the_cli_takes_every_kind() -> None:
    from rf_world.cli import _build_parser

    for kind in KINDS:
        args = _build_parser().parse_args(["generate", kind, "--seed", "0", "--out", "x"])
        assert (args.kind, args.seed, args.count) == (kind, 0, 1)
