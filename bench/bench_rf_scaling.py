"""Benchmark: how the fast engine's map time grows with building size.

    .venv/bin/python bench/bench_rf_scaling.py [--copies 1 2 4] [--repeats 3]

Builds K copies of floorplan1 side by side (the copies share their east/west outer walls, the
victim and the start stay in the first copy: 4.7k/9.4k/18.7k cells and 7/15/31 inner walls for
K = 1/2/4) and prints, per K, the median wall time of `compute_map` (one map, after a warm-up)
and of the whole `rf-world map` command (five maps and four heat-map PNGs, empty cache).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from rf_world.maps import compute_map
from rf_world.mission import Mission, load_mission

REPO = Path(__file__).resolve().parents[1]


def tiled_mission(base: Mission, copies: int) -> Mission:
    """`copies` of `base` side by side along x; the victim and the start in the first copy."""
    data: dict[str, Any] = base.model_dump(mode="json", by_alias=True)
    fp = data["floorplan"]
    w = fp["size_m"][0]
    outer = fp["outer_walls"]
    walls, openings = [], []
    for i in range(copies):
        dx = i * w
        for wall in fp["walls"]:
            walls.append({**wall, "from": [wall["from"][0] + dx, wall["from"][1]],
                          "to": [wall["to"][0] + dx, wall["to"][1]]})
        for op in fp["openings"]:
            openings.append({**op, "center": [op["center"][0] + dx, op["center"][1]]})
        if i > 0:  # the shared outer wall between copy i-1 and copy i
            walls.append({"from": [dx, 0.0], "to": [dx, fp["size_m"][1]],
                          "thickness_m": outer["thickness_m"], "material": outer["material"]})
    # An opening on the last copy's east outer wall stays on the plan's east wall.
    return base.with_changes(name=f"{base.name}-x{copies}", floorplan={
        "size_m": [w * copies, fp["size_m"][1]], "walls": walls, "openings": openings})


def _median(fn: Any, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _command_s(mission: Mission, repeats: int) -> float:
    rf_world = Path(sys.executable).with_name("rf-world")
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{mission.name}.yaml"
        path.write_text(yaml.safe_dump(mission.model_dump(mode="json", by_alias=True)))
        for r in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([str(rf_world), "map", str(path), "--out", f"{tmp}/out{r}",
                            "--cache-dir", f"{tmp}/cache{r}", "--no-progress"],
                           check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", type=Path, default=REPO / "missions" / "floorplan1.yaml")
    parser.add_argument("--copies", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-command", action="store_true", help="skip `rf-world map`")
    args = parser.parse_args()
    base = load_mission(args.mission)
    print(f"{base.name} x K side by side, order {base.radio.reflections}, "
          f"{args.repeats} repeats (medians)")
    for k in args.copies:
        m = tiled_mission(base, k)
        one = compute_map(m)
        cells = one.rss_dbm.shape[1] * one.rss_dbm.shape[2]
        t_map = _median(lambda m=m: compute_map(m), args.repeats)
        line = (f"K={k}: {cells} cells, {len(m.floorplan.walls)} walls: compute_map "
                f"{t_map:6.2f} s")
        if not args.no_command:
            line += f", rf-world map {_command_s(m, args.repeats):6.2f} s"
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
