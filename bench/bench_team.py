"""A team of drones sharing one search (issue 19): U = 1..4 drones, K victims, noisy worlds.

    python bench/bench_team.py [--uavs 1,2,3,4] [--k 1,3] [--part a|b|ab] [--searches N]
        [--methods descent,q_policy] [--policy-a NAME=PATH ...] [--policy-b PATH]
        [--buildings 10] [--out DIR]

Part (a): both paper plans; part (b): generated buildings with held-out seeds (bench_search's).
Each method flies as a team sharing one posterior per phone and as drones that do not share
(`companion eval --uavs U`'s evaluation, `companion/evaluation/team.py`). Columns: found-all,
`time_to_all_s` (median; a search that missed a victim counts its budget), its speedup over
one drone (the U = 1 run of the same searches), total path, near misses, holds, and for U > 1
the same for the drones that do not share. Each block also prints the oracles' speedup: the
median over searches of the shortest tour through every victim (one drone that knows where
they are) over the farthest victim's shortest path (a team of U >= K that knows, a drone per
victim): what knowing the answer makes of a team, the geometry's part of the speedup.
Bars (K = 3): three drones reach time_to_all_s <= 0.5x one drone's with found-all >= 95 %;
sharing beats not sharing on time and found-all; goal beyond: speedup >= 2.5 with three
drones, >= 3.2 with four, 0 near misses in every run.

Writes OUT/bench_team.json and a PNG of one search per part, K and U.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_search import WORLDS, buildings  # noqa: E402

from companion.evaluation.plot import plot_team  # noqa: E402
from companion.evaluation.several import draw_victim_sets  # noqa: E402
from companion.evaluation.team import summarise_team  # noqa: E402
from companion.evaluation.team_eval import evaluate_team  # noqa: E402
from companion.evaluation.truth import WorldDraw  # noqa: E402
from companion.evaluation.victims_setup import make_searchers  # noqa: E402
from companion.search.plan import KnownPlan  # noqa: E402
from rf_world.mission import load_mission  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", choices=("a", "b", "ab"), default="ab")
    p.add_argument("--uavs", default="1,2,3,4")
    p.add_argument("--k", default="1,3")
    p.add_argument("--searches", type=int, default=10, help="searches per paper plan and K")
    p.add_argument("--searches-b", type=int, default=3, help="searches per building and K")
    p.add_argument("--buildings", type=int, default=10)
    p.add_argument("--buildings-dir", default=None)
    p.add_argument("--held-out-seed", type=int, default=1000)
    p.add_argument("--methods", default="descent")
    p.add_argument("--policy-a", action="append", default=[], metavar="NAME=PATH")
    p.add_argument("--policy-b", default=None)
    p.add_argument("--plans", default="missions/floorplan1.yaml,missions/floorplan2.yaml")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--world-seed", type=int, default=1)
    p.add_argument("--out", default="bench/out/team")
    args = p.parse_args()
    try:
        uavs = [int(x) for x in args.uavs.split(",") if x.strip()]
        ks = [int(x) for x in args.k.split(",") if x.strip()]
    except ValueError:
        p.error("--uavs and --k: comma-separated whole numbers")
    if not uavs or min(uavs) < 1 or 1 not in uavs:
        p.error("--uavs: whole numbers >= 1, including 1 (the speedup's baseline)")
    if not ks or min(ks) < 1:
        p.error("--k: whole numbers >= 1")
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    policies_a = dict(item.split("=", 1) for item in args.policy_a)
    parts: list[tuple[str, list[Path], int]] = []
    if "a" in args.part:
        parts.append(("a", [Path(x) for x in args.plans.split(",") if x], args.searches))
    if "b" in args.part:
        parts.append(("b", buildings(args, out), args.searches_b))
    draw = WorldDraw(**WORLDS["noisy"])  # type: ignore[arg-type]
    report: dict[str, Any] = {"methods": methods, "world": WORLDS["noisy"], "rows": []}
    for part, files, n in parts:
        missions = [load_mission(f) for f in files]
        for k in ks:
            base: dict[str, float | None] = {}
            for u in sorted(uavs):
                t0 = time.perf_counter()
                runs: dict[str, list[Any]] = {}
                bounds: list[tuple[float, float]] = []
                first = None
                for mission in missions:
                    plan = KnownPlan.of(mission)
                    policy = (policies_a.get(mission.name) if part == "a" else args.policy_b)
                    here = tuple(m for m in methods if m != "q_policy" or policy)
                    searchers = make_searchers(mission, plan, here, draw,
                                               Path(policy) if policy else None)
                    sets = draw_victim_sets(plan, n, k, np.random.default_rng((args.seed, k)))
                    ev = evaluate_team(mission, sets, searchers=searchers, methods=here,
                                       uavs=u, seed=args.seed, world_seed=args.world_seed,
                                       draw=draw, plan=plan)
                    first = first or ev
                    bounds += ev.bounds
                    budget = ev.budget_s
                    for m, rs in ev.runs.items():
                        runs.setdefault(m, []).extend(rs)
                summaries = {m: summarise_team(rs, budget_s=budget) for m, rs in runs.items()}
                wall = time.perf_counter() - t0
                ratio = [t / f for t, f in bounds if f > 0 and np.isfinite(t)]
                bound = float(np.median(ratio)) if ratio else None
                print(f"part {part}, K = {k}, U = {u} ({wall:.0f} s); the oracles' speedup "
                      f"(U >= K): {'-' if bound is None else f'{bound:.2f}'} (median of "
                      "tour / farthest victim's shortest path)")
                print(f"  {'method':<16} {'found all':>9} {'time to all s':>13} {'speedup':>7} "
                      f"{'total path m':>12} {'near misses':>11} {'holds':>6}")
                for m, s in summaries.items():
                    root = m.removesuffix("_alone")
                    if u == 1 and m == root:
                        base[root] = s["time_to_all_s"]
                    if u == 1 and m != root:
                        continue  # one drone alone is the team of one
                    t = s["time_to_all_s"]
                    b = base.get(root)
                    speed = (b / t) if (t and b) else None
                    print(f"  {m:<16} {100 * s['found_all_rate']:>8.1f}% "
                          f"{'-' if t is None else f'{t:.1f}':>13} "
                          f"{'-' if speed is None else f'{speed:.2f}':>7} "
                          f"{s['total_path_m']:>12.1f} {s['near_misses']:>11d} "
                          f"{s['holds']:>6d}")
                    report["rows"].append({"part": part, "k": k, "uavs": u, "method": m,
                                           "speedup": speed, "speedup_bound": bound, **s,
                                           "wall_s": wall})
                if u > 1 and first is not None:
                    png = out / f"team-{part}-k{k}-u{u}.png"
                    plot_team(first, png)
                    print(f"  wrote {png}")
                if k == 3 and u == 3:
                    for m in (x for x in summaries if not x.endswith("_alone")):
                        s, alone = summaries[m], summaries.get(f"{m}_alone")
                        b = base.get(m)
                        ok = (b and s["time_to_all_s"] and s["time_to_all_s"] <= 0.5 * b
                              and s["found_all_rate"] >= 0.95)
                        print(f"  bar (3 drones, K = 3: time <= 0.5x one drone's, found-all "
                              f">= 95 %): {m} {'met' if ok else 'NOT met'}")
                        if alone:
                            better = (s["time_to_all_s"] or 1e9) < (alone["time_to_all_s"]
                                                                    or 1e9) and \
                                s["found_all_rate"] >= alone["found_all_rate"]
                            print(f"  bar (sharing beats not sharing on time and found-all): "
                                  f"{m} {'met' if better else 'NOT met'}")
    (out / "bench_team.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(f"wrote {out / 'bench_team.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
