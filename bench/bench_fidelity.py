"""Benchmark: the fast engine against Sionna RT, plan by plan (isotropic antennas).

    .venv/bin/python bench/bench_fidelity.py [PLAN.yaml ...] [--rays 1e7] [--depth 6]
        [--orders mission 4 6] [--out docs/fidelity] [--repeats 3]

Plans: every mission in `missions/` and the hand-written plans in `bench/fidelity_missions/`
(`rf-world generate` was not on main when this was written), unless given. For each plan the
victim's and the drone's antennas are made isotropic (omni, 0 dBi) and both engines compute
the map: Sionna RT twice (`--rays` and `--rays` + 1009 rays, i.e. two ray lattices, seeds 42
and 43; averaged in power), per polarisation (V and H, averaged: unpolarised), depth
`--depth`, no diffraction; ours at each reflection order of `--orders` ("mission" is the
plan's own `radio.reflections`).

Sionna's map holds the mean power over each cell; ours holds the value at each cell's centre,
which behind a door gap or a wall's end can sit on either side of a sharp shadow edge. The
comparison therefore averages ours over `--cell-points` x `--cell-points` points per cell
(in mW) too; the point map's figures are given beside. Statistics over the free cells where
either engine reaches the receiver's sensitivity (-95 dBm by default), both floored there:
bias (ours - Sionna), RMSE, Pearson r and the 90th percentile of |ours - Sionna|, in dB; the
RMSE between the two Sionna runs says how much of that is Sionna's own sampling noise (their
mean carries about half of it). Wall times: Sionna's two solves (as recorded in its cache
when re-run) and the median of `--repeats` fast maps (point maps) after a warm-up. Writes
`fidelity.json`, `README.md` (the table) and a difference heat map PNG per plan and order
into `--out`, and prints the table.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rf_world.engines import check_engine
from rf_world.maps import RssMap, compute_map, default_cache_dir, draw_plan
from rf_world.mission import Mission, load_mission

REPO = Path(__file__).resolve().parents[1]


def isotropic(mission: Mission) -> Mission:
    """The mission with omni 0 dBi antennas at both ends (the comparison's setting)."""
    omni = {"pattern": "omni", "gain_dbi": 0.0}
    return mission.with_changes(victim={"antenna": omni}, uav={"receiver": {"antenna": omni}})


def sensitivity_dbm(mission: Mission) -> float:
    return mission.uav.receiver.sensitivity_dbm


def floored(dbm: NDArray[np.float64], floor_dbm: float) -> NDArray[np.float64]:
    """The map (dBm) with every cell below `floor_dbm` set to it, no signal (NaN, the maps'
    mark for a reading below the sensitivity) included: `np.maximum` would keep the NaN."""
    return np.fmax(dbm, floor_dbm)


def agreement(ours: NDArray[np.float64], ref: NDArray[np.float64], free: NDArray[np.bool_],
              floor_dbm: float) -> dict[str, float]:
    """bias, RMSE, r, p90 (dB) over free cells where either map reaches `floor_dbm`, both
    floored there; `n` the number of such cells. A NaN cell (no signal) does not reach it."""
    sel = free & ((ours >= floor_dbm) | (ref >= floor_dbm))
    a = floored(ours[sel], floor_dbm)
    b = floored(ref[sel], floor_dbm)
    d = a - b
    r = float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and a.std() > 0 and b.std() > 0 else \
        float("nan")
    return {"n": int(sel.sum()), "bias_db": float(d.mean()),
            "rmse_db": float(np.sqrt(np.mean(d ** 2))), "r": r,
            "p90_db": float(np.percentile(np.abs(d), 90))}


def cell_average_dbm(mission: Mission, n: int) -> NDArray[np.float64]:
    """Our deterministic map [ny, nx] averaged (in mW) over n x n points per cell: the same
    quantity as Sionna's radio map, the mean power over each cell."""
    from rf_world.grid import SearchGrid
    from rf_world.radio import RadioScene

    grid = SearchGrid(mission)
    s = grid.spec.spacing_m
    centres = grid.spec.centers().reshape(-1, 2)
    scene = RadioScene(mission)
    offsets = (np.arange(n) - (n - 1) / 2) * s / n
    acc = np.zeros(len(centres))
    for dx in offsets:
        for dy in offsets:
            p = np.column_stack([centres + [dx, dy], np.full(len(centres),
                                                              mission.uav.altitude_m)])
            acc += 10.0 ** (scene.mean_rss_dbm(p, 0.0)[:, 0] / 10.0)
    with np.errstate(divide="ignore"):
        return np.asarray(10.0 * np.log10(acc / n ** 2)).reshape(grid.spec.shape)


def difference_png(mission: Mission, ours: RssMap, ref: NDArray[np.float64], floor_dbm: float,
                   title: str, path: Path) -> None:
    """Ours, Sionna's, and their difference (both floored at the sensitivity) side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = mission.floorplan.size_m
    fig, axes = plt.subplots(1, 3, figsize=(16, 0.6 + 4.0 * h / w), dpi=100,
                             layout="constrained")
    s = float(ours.x_m[1] - ours.x_m[0])
    extent = (ours.x_m[0] - s / 2, ours.x_m[-1] + s / 2, ours.y_m[0] - s / 2, ours.y_m[-1] + s / 2)
    a = ours.rss_dbm[0].astype(float)
    top = float(np.nanmax(np.where(ours.free, np.maximum(a, ref), np.nan)))
    diff = floored(a, floor_dbm) - floored(ref, floor_dbm)
    panels = ((a, "ours (dBm)", "viridis", floor_dbm, top),
              (ref, "Sionna RT (dBm)", "viridis", floor_dbm, top),
              (diff, "ours - Sionna (dB)", "RdBu_r", -12.0, 12.0))
    for ax, (data, label, cmap, lo, hi) in zip(axes, panels, strict=True):
        ax.set_facecolor("#d9d9d9")
        img = ax.imshow(np.where(ours.free, data, np.nan), origin="lower", extent=extent,
                        cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest")
        draw_plan(ax, mission, legend=False, start=False)
        fig.colorbar(img, ax=ax, label=label, shrink=0.8)
    fig.suptitle(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def _median_s(fn: Any, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_plan(path: Path, args: argparse.Namespace, settings: Any) -> list[dict[str, Any]]:
    from rf_world.engines.sionna_engine import grid_mean_dbm, result_for

    base = load_mission(path)
    iso = isotropic(base)
    floor = sensitivity_dbm(base)
    cache = args.cache_dir
    # Two independent Sionna runs: their mean is the reference, their disagreement the
    # reference's own noise. Sionna launches its rays on a Fibonacci lattice fixed by their
    # number (the seed only draws reflection or transmission), so the second run launches
    # 1009 rays more: another lattice.
    runs = [dataclasses.replace(settings, rays=settings.rays + 1009 * k, seed=settings.seed + k)
            for k in range(2)]
    results = [result_for(iso, s, cache) for s in runs]
    grids = [grid_mean_dbm(iso, s, cache_dir=cache)[:, 0] for s in runs]
    shape = compute_map(iso.with_changes(radio={"reflections": 0})).free.shape
    with np.errstate(divide="ignore"):
        ref = (10 * np.log10(np.mean([10 ** (g / 10) for g in grids], axis=0))).reshape(shape)
    free = compute_map(iso.with_changes(radio={"reflections": 0})).free
    noise = agreement(grids[0].reshape(shape), grids[1].reshape(shape), free, floor)
    sionna_s = sum(r.wall_s for r in results)
    rows = []
    orders = [base.radio.reflections if o == "mission" else int(o) for o in args.orders]
    for order in dict.fromkeys(orders):
        m = iso.with_changes(radio={"reflections": order})
        ours = compute_map(m)
        t_fast = _median_s(lambda m=m: compute_map(m), args.repeats)
        point = agreement(ours.rss_dbm[0].astype(float), ref, ours.free, floor)
        avg = cell_average_dbm(m, args.cell_points)
        stats = agreement(avg, ref, ours.free, floor)
        ours = dataclasses.replace(ours, rss_dbm=avg[None].astype(np.float32))
        row = {"plan": base.name, "source": str(path.relative_to(REPO)) if path.is_relative_to(
            REPO) else str(path), "order": order, **stats,
            **{f"point_{k}": v for k, v in point.items()}, "fast_s": t_fast,
            "sionna_s": sionna_s, "sionna_run_rmse_db": noise["rmse_db"],
            "cells": int(ours.free.sum()),
            "frequency_hz": base.victim.frequency_hz, "sensitivity_dbm": floor}
        png = args.out / f"{base.name}-order{order}.png"
        difference_png(m, ours, ref, floor,
                       f"{base.name}, isotropic antennas: ours (order {order}, cell means) vs "
                       "Sionna RT "
                       f"(2 x {settings.rays:.0e} rays x V/H, depth {settings.max_depth}); RMSE "
                       f"{stats['rmse_db']:.1f} dB, bias {stats['bias_db']:+.1f} dB", png)
        row["png"] = png.name
        rows.append(row)
        print(_line(row), flush=True)
    return rows


def _line(r: dict[str, Any]) -> str:
    return (f"| {r['plan']} | {r['order']} | {r['rmse_db']:.2f} | {r['bias_db']:+.2f} | "
            f"{r['r']:.3f} | {r['p90_db']:.2f} | {r['point_rmse_db']:.2f} | "
            f"{r['point_bias_db']:+.2f} | {r['n']} | {r['fast_s']:.2f} | "
            f"{r['sionna_s']:.0f} | {r['sionna_run_rmse_db']:.2f} |")


HEADER = ("| plan | order | RMSE dB | bias dB | r | p90 dB | point RMSE dB | point bias dB "
          "| cells | ours s | Sionna s | Sionna run-to-run RMSE dB |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plans", nargs="*", type=Path)
    parser.add_argument("--rays", type=float, default=1e7, help="Sionna rays per polarisation")
    parser.add_argument("--depth", type=int, default=6, help="Sionna interactions per ray")
    parser.add_argument("--orders", nargs="+", default=["mission"],
                        help="our reflection orders to compare ('mission' = the plan's)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cell-points", type=int, default=3,
                        help="our cell means average N x N points per cell")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "fidelity")
    parser.add_argument("--cache-dir", type=Path, default=None,
                        help="Sionna results cache (default: the map cache)")
    args = parser.parse_args()
    args.cache_dir = args.cache_dir or default_cache_dir()
    check_engine("sionna")
    from rf_world.engines.sionna_engine import SionnaSettings

    settings = SionnaSettings(rays=int(args.rays), max_depth=args.depth)
    plans = args.plans or sorted((REPO / "missions").glob("*.yaml")) + sorted(
        (REPO / "bench" / "fidelity_missions").glob("*.yaml"))
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"Sionna RT {settings.to_meta()['sionna_rt']}: {settings.rays:.0e} rays per "
          f"polarisation (V and H averaged), depth {settings.max_depth}, no diffraction; "
          f"isotropic antennas; cells where either engine reaches the sensitivity", flush=True)
    print(HEADER, flush=True)
    rows = []
    for path in plans:
        rows.extend(bench_plan(path.resolve(), args, settings))
    (args.out / "fidelity.json").write_text(json.dumps(
        {"settings": settings.to_meta(), "command": " ".join(sys.argv), "rows": rows}, indent=1))
    table = "\n".join([HEADER, *(_line(r) for r in rows)])
    (args.out / "README.md").write_text(
        "# Fast engine vs Sionna RT\n\n" + (__doc__ or "").split("\n\n", 2)[2] + "\n\n"
        f"Command: `{' '.join(sys.argv)}`\n\n{table}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
