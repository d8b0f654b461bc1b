"""Several victims per search (issue 18): every method, paper plans and unseen buildings.

    python bench/bench_multi.py [--k 1,2,3,5] [--searches N] [--buildings 10]
        [--methods q_policy,descent,sa_infotaxis,cell_oracle,shortest]
        [--policy-a floorplan1=g1.npz --policy-a floorplan2=g2.npz] [--policy-b corpus.npz]
        [--train] [--interference on,off] [--out DIR]

Part (a): both paper plans; part (b): `--buildings` generated buildings with held-out seeds
(bench_search's, `--held-out-seed`), the policy trained on a generated corpus. Noisy worlds
(shadowing 6 dB, Rician K = 6 dB, noise 2 dB). For each K, N searches of K victims at least
5 m apart (`companion eval --victims random:N --per-search K`'s evaluation; K = 1 is the
one-victim evaluation, no frames), with interference on and, for K > 1, off (every phone on a
carrier of its own: what the collisions cost).

Columns per method: found-all, victims found, false finds (per victim), tour ratio (path over
the exact shortest tour through every found disc, over the searches that found all), median
steps, frames lost to collisions. Bars (issue 18, K = 3, noisy, interference on): found-all
>= 90 %, false finds <= 2 %, tour ratio <= 2.5 on the paper plans; goal beyond: found-all >=
97 % at K = 5 and a tour ratio within 1.5x the cell oracle's.

Writes OUT/bench_multi.json and, per part and K, a PNG of one search's tours.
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

from bench_search import WORLDS, parts_of  # noqa: E402

from companion.evaluation.plot import plot_phones  # noqa: E402
from companion.evaluation.several import draw_victim_sets, summarise_phones  # noqa: E402
from companion.evaluation.several_eval import evaluate_phones  # noqa: E402
from companion.evaluation.truth import WorldDraw  # noqa: E402
from companion.evaluation.victims import (  # noqa: E402
    draw_victims,
    evaluate_unknown,
    summarise_runs,
)
from companion.evaluation.victims_setup import (  # noqa: E402
    SINGLE_PHONE,
    UsageError,
    make_searchers,
    resolve_methods,
)
from companion.search import factory  # noqa: E402
from companion.search.plan import KnownPlan  # noqa: E402
from rf_world.mission import Mission, load_mission  # noqa: E402


def run_plan(mission: Mission, k: int, n: int, methods: tuple[str, ...], policy: Path | None,
             interference: bool, args: argparse.Namespace) -> Any:
    """One plan's N searches of K (the K = 1 evaluation for one victim)."""
    plan = KnownPlan.of(mission)
    draw = WorldDraw(**WORLDS["noisy"])  # type: ignore[arg-type]
    here = tuple(m for m in methods if (m != "q_policy" or policy is not None)
                 and (k == 1 or m not in SINGLE_PHONE))
    searchers = make_searchers(mission, plan, here, draw, policy)
    rng = np.random.default_rng((args.seed, k))
    if k == 1:
        return evaluate_unknown(mission, draw_victims(plan, n, rng), searchers=searchers,
                                methods=here, seed=args.seed, world_seed=args.world_seed,
                                draw=draw, plan=plan)
    return evaluate_phones(mission, draw_victim_sets(plan, n, k, rng), searchers=searchers,
                           methods=here, seed=args.seed, world_seed=args.world_seed, draw=draw,
                           plan=plan, interference=interference)


def summaries_of(evs: list[Any], k: int) -> dict[str, dict[str, Any]]:
    """Every plan's runs of a method pooled into one summary."""
    out: dict[str, dict[str, Any]] = {}
    for m in evs[0].methods:
        runs = [r for ev in evs if m in ev.runs for r in ev.runs[m]]
        out[m] = summarise_runs(runs) if k == 1 else summarise_phones(runs)
    return out


def table(part: str, k: int, interference: bool, s: dict[str, dict[str, Any]]) -> str:
    head = (f"part {part}, K = {k}, interference {'on' if interference else 'off'}\n"
            f"  {'method':<13} {'searches':>8} {'found all':>9} {'victims':>8} {'false':>6} "
            f"{'tour ratio':>10} {'med steps':>9} {'frames lost':>11}")
    lines = [head]
    for m, v in s.items():
        ratio = "-" if v["tour_ratio"] is None else f"{v['tour_ratio']:.3f}"
        lines.append(f"  {m:<13} {v['n_searches']:>8d} {100 * v['found_all_rate']:>8.1f}% "
                     f"{100 * v['victim_success_rate']:>7.1f}% "
                     f"{100 * v['false_find_rate']:>5.1f}% {ratio:>10} "
                     f"{v['median_steps']:>9.1f} {100 * v['frames_lost_rate']:>10.2f}%")
    return "\n".join(lines)


def bars(part: str, k: int, s: dict[str, dict[str, Any]]) -> list[str]:
    out = []
    oracle = s.get("cell_oracle", {}).get("tour_ratio")
    for m, v in s.items():
        if m in ("shortest", "cell_oracle"):
            continue
        if k == 3:
            ok = v["found_all_rate"] >= 0.90 and v["false_find_rate"] <= 0.02 and (
                part != "a" or (v["tour_ratio"] is not None and v["tour_ratio"] <= 2.5))
            out.append(f"  bar (K = 3: found-all >= 90 %, false <= 2 %"
                       f"{', tour ratio <= 2.5' if part == 'a' else ''}): {m} "
                       f"{'met' if ok else 'NOT met'}")
        if k == 5:
            ok = v["found_all_rate"] >= 0.97 and (
                oracle is not None and v["tour_ratio"] is not None
                and v["tour_ratio"] <= 1.5 * oracle)
            out.append(f"  goal beyond (K = 5: found-all >= 97 %, tour ratio <= 1.5x the "
                       f"oracle's): {m} {'met' if ok else 'not met'}")
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", choices=("a", "b", "ab"), default="ab")
    p.add_argument("--k", default="1,2,3,5", help="victims per search, comma-separated")
    p.add_argument("--searches", type=int, default=20, help="searches per plan and K (part a)")
    p.add_argument("--searches-b", type=int, default=5, help="searches per building and K")
    p.add_argument("--buildings", type=int, default=10, help="generated buildings in part b")
    p.add_argument("--methods", default=None, help="comma-separated (default: all there are)")
    p.add_argument("--plans", default="missions/floorplan1.yaml,missions/floorplan2.yaml")
    p.add_argument("--interference", default="on,off", help="on, off or on,off")
    p.add_argument("--policy-a", action="append", default=[], metavar="NAME=PATH")
    p.add_argument("--policy-b", default=None, metavar="PATH")
    p.add_argument("--train", action="store_true", help="train the missing policies")
    p.add_argument("--train-episodes", type=int, default=None)
    p.add_argument("--corpus-per-kind", type=int, default=10)
    p.add_argument("--held-out-seed", type=int, default=1000)
    p.add_argument("--buildings-dir", default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--world-seed", type=int, default=1)
    p.add_argument("--train-seed", type=int, default=0)
    p.add_argument("--out", default="bench/out/multi")
    args = p.parse_args()
    try:
        ks = [int(x) for x in args.k.split(",") if x.strip()]
    except ValueError:
        p.error(f"--k: comma-separated whole numbers, got {args.k!r}")
    if not ks or min(ks) < 1:
        p.error(f"--k: each K must be >= 1, got {args.k!r}")
    modes = [x.strip() for x in args.interference.split(",") if x.strip()]
    if not modes or any(x not in ("on", "off") for x in modes):
        p.error(f"--interference: on, off or on,off, got {args.interference!r}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    any_policy = bool(args.policy_a or args.policy_b or args.train)
    try:
        methods = resolve_methods(args.methods, any_policy, tuple(factory.SEARCHER_KINDS))
    except UsageError as exc:
        p.error(str(exc))
    methods = tuple(m for m in methods if m not in SINGLE_PHONE)
    report: dict[str, Any] = {"methods": methods, "seed": args.seed,
                              "world_seed": args.world_seed, "world": WORLDS["noisy"],
                              "runs": [], "training_s": {}}
    parts = parts_of(args, out, methods, report["training_s"], n_a=args.searches,
                     n_b=args.searches_b)
    for name, wall in report["training_s"].items():
        print(f"training {name}: {wall:.1f} s (over random victims, plan models included)")
    for part, files, pol, n in parts:
        missions = [(load_mission(f), pol[str(f)]) for f in files]
        for k in ks:
            for mode in (modes if k > 1 else ["on"]):
                t0 = time.perf_counter()
                evs = [run_plan(m, k, n, methods, policy, mode == "on", args)
                       for m, policy in missions]
                s = summaries_of(evs, k)
                print(table(part, k, mode == "on", s), flush=True)
                for line in bars(part, k, s):
                    print(line)
                wall = time.perf_counter() - t0
                print(f"  ({wall:.0f} s)")
                if k > 1 and mode == "on":
                    png = out / f"multi-{part}-k{k}.png"
                    plot_phones(evs[0], png)
                    print(f"  wrote {png}")
                report["runs"].append({
                    "part": part, "k": k, "interference": mode == "on", "summaries": s,
                    "plans": [ev.mission.name for ev in evs], "wall_s": wall,
                    "median_decision_ms": {m: v.get("median_decision_ms") for m, v in s.items()},
                })
    (out / "bench_multi.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(f"wrote {out / 'bench_multi.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
