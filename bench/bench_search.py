"""Searching for victims nobody knows the place of: every method, known and unseen buildings.

    python bench/bench_search.py [--part a|b|ab] [--victims N] [--buildings N]
        [--methods q_policy,infotaxis,greedy,cell_oracle,shortest] [--worlds clean,noisy]
        [--plans missions/floorplan1.yaml,missions/floorplan2.yaml] [--world-engine fast]
        [--policy-a floorplan1=g1.npz --policy-a floorplan2=g2.npz] [--policy-b corpus.npz]
        [--train] [--buildings-dir DIR] [--drift PCT,PCT,...] [--out DIR]

Part (a): both paper plans x 50 random victims (issue 8's first bar: noisy, success >= 95 %,
false finds <= 2 %, SPL >= 0.7). Part (b): generated buildings (office, hospital, warehouse)
with seeds never used in training (`--held-out-seed` on, default 1000) x 25 victims each, the
policy trained on a generated corpus (bar: noisy, success >= 85 %). Buildings come from
`--buildings-dir` (mission files) or are generated with `rf_world.generate` into OUT.

Each part runs clean and noisy (shadowing 6 dB, Rician K = 6 dB, noise 2 dB); the world's
draws come from `--world-seed`, never the training seed. Without `--policy-*` and `--train`
there is no q_policy row. `--train` trains the missing policies over random victims
(`companion.search.training`, what `companion train --victims random` runs; timed, the plan
models included: the training time reported). Decision time is the
median over searches of each search's median decision (a flight step's compute).

`--drift 0,0.5,1,2` flies every search again on a position estimate that drifts by that
percentage of the distance flown (companion/evaluation/drift.py) and ends with a table of
success and SPL per method and drift.

Writes OUT/bench_search.json (every summary and per-victim row) and a PNG per plan and world.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.evaluation.drift import Drift  # noqa: E402
from companion.evaluation.plot import plot_victims  # noqa: E402
from companion.evaluation.truth import WorldDraw  # noqa: E402
from companion.evaluation.victims import (  # noqa: E402
    SearchRun,
    draw_victims,
    evaluate_unknown,
    summarise_runs,
)
from companion.evaluation.victims_setup import (  # noqa: E402
    UsageError,
    format_summary,
    make_searchers,
    resolve_methods,
)
from companion.search import factory  # noqa: E402
from companion.search.plan import KnownPlan  # noqa: E402
from rf_world.mission import Mission, load_mission  # noqa: E402

WORLDS = {"clean": {"sigma_db": 0.0, "fading": "none", "noise_db": 0.0},
          "noisy": {"sigma_db": 6.0, "fading": "rician", "rician_k_db": 6.0, "noise_db": 2.0}}
KINDS = ("office", "hospital", "warehouse")
BARS = {("a", "noisy"): {"success_rate": 0.95, "false_find_rate": 0.02, "spl": 0.7},
        ("b", "noisy"): {"success_rate": 0.85}}


def train_policy(sources: list[Path], out: Path, args: argparse.Namespace) -> float:
    """Train a Q-policy over random victims on `sources` (companion.search.training, what
    `companion train --victims random` runs) into `out`; wall seconds, models included."""
    from companion.search.training import (
        RandomVictimsConfig,
        save_random_policy,
        train_random_victims,
    )

    kw: dict[str, Any] = {"seed": args.train_seed}
    if args.train_episodes:
        kw["episodes"] = args.train_episodes
    t0 = time.perf_counter()
    trained = train_random_victims([load_mission(f) for f in sources],
                                   RandomVictimsConfig(**kw), progress=True)
    wall = time.perf_counter() - t0
    save_random_policy(trained, out)
    return wall


def buildings(args: argparse.Namespace, out: Path) -> list[Path]:
    """Part (b)'s mission files: from --buildings-dir, else generated (held-out seeds)."""
    if args.buildings_dir:
        given = sorted(Path(args.buildings_dir).glob("*.yaml"))
        if not given:
            raise SystemExit(f"bench_search: --buildings-dir {args.buildings_dir}: no *.yaml")
        return given[:args.buildings]
    try:
        from rf_world.generate import write_buildings
    except ImportError:
        raise SystemExit("bench_search: part b needs --buildings-dir or rf_world.generate "
                         "(rf-world generate)") from None
    target = out / "buildings"
    per_kind = [args.buildings // len(KINDS) + (i < args.buildings % len(KINDS))
                for i in range(len(KINDS))]
    files: list[Path] = []
    for kind, count in zip(KINDS, per_kind, strict=True):
        if count:
            files += [p for p in write_buildings(kind, args.held_out_seed, count, target)
                      if p.suffix == ".yaml"]
    return files


def corpus(args: argparse.Namespace, out: Path) -> Path:
    """The training corpus of part (b): generated with seeds below the held-out ones."""
    from rf_world.generate import write_buildings

    if args.corpus_per_kind > args.held_out_seed:
        raise SystemExit("bench_search: the corpus seeds reach the held-out seeds")
    target = out / "corpus"
    for kind in KINDS:
        write_buildings(kind, 0, args.corpus_per_kind, target)
    return target


Part = tuple[str, list[Path], dict[str, Path | None], int]
"""A bench part: its name, its mission files, each file's q_policy (None: none), its count."""


def parts_of(args: argparse.Namespace, out: Path, methods: Sequence[str],
             training_s: dict[str, float], *, n_a: int, n_b: int) -> list[Part]:
    """Part a (`--plans`, a policy per plan from `--policy-a`) and part b (generated held-out
    buildings, one `--policy-b`), as `--part` asks; `--train` trains the policies missing
    (timed into `training_s`). `n_a`, `n_b`: each part's count of victims or searches."""
    policies_a = dict(item.split("=", 1) for item in args.policy_a)
    parts: list[Part] = []
    if "a" in args.part:
        plans = [Path(x) for x in args.plans.split(",") if x]
        pol: dict[str, Path | None] = {}
        for f in plans:
            name = load_mission(f).name
            path = policies_a.get(name)
            if path is None and args.train and "q_policy" in methods:
                path = str(out / f"{name}.npz")
                training_s[name] = train_policy([f], Path(path), args)
            pol[str(f)] = Path(path) if path else None
        parts.append(("a", plans, pol, n_a))
    if "b" in args.part:
        files = buildings(args, out)
        pb = Path(args.policy_b) if args.policy_b else None
        if pb is None and args.train and "q_policy" in methods:
            pb = out / "corpus.npz"
            training_s["corpus"] = train_policy(sorted(corpus(args, out).glob("*.yaml")), pb,
                                                args)
        parts.append(("b", files, {str(f): pb for f in files}, n_b))
    return parts


def run_world(mission: Mission, n_victims: int, world: str, methods: tuple[str, ...],
              policy: Path | None, args: argparse.Namespace, bar: Any,
              drift_pct: float = 0.0) -> Any:
    plan = KnownPlan.of(mission)
    draw = WorldDraw(**WORLDS[world])  # type: ignore[arg-type]
    victims = draw_victims(plan, n_victims, np.random.default_rng(args.seed))
    here = tuple(m for m in methods if m != "q_policy" or policy is not None)
    searchers = make_searchers(mission, plan, here, draw, policy)
    settings = None
    if args.world_engine != "fast":
        from rf_world.engines import engine_settings

        settings = engine_settings(argparse.Namespace(
            engine=args.world_engine, sionna_rays=None, sionna_depth=None,
            sionna_diffraction=False))
    return evaluate_unknown(mission, victims, searchers=searchers, methods=here,
                            seed=args.seed, world_seed=args.world_seed, draw=draw,
                            engine=args.world_engine, engine_settings=settings, plan=plan,
                            progress=bar.update,
                            drift=Drift(drift_pct, seed=args.world_seed) if drift_pct else None)


def drift_table(table: dict[tuple[str, str, float], dict[str, dict[str, Any]]]) -> str:
    """Success and SPL per method and drift, each part and world (the drift bar: at 1 %,
    success at most 3 points below 0 %)."""
    lines = []
    for part, world in dict.fromkeys((p, w) for p, w, _d in table):
        drifts = sorted(d for p, w, d in table if (p, w) == (part, world))
        lines.append(f"part {part}, {world}: success % / SPL by odometry drift")
        lines.append(f"  {'method':<14}" + "".join(f"{f'{d:g} %':>16}" for d in drifts))
        for method in table[(part, world, drifts[0])]:
            cells = [table[(part, world, d)][method] for d in drifts]
            lines.append(f"  {method:<14}" + "".join(
                f"{100 * c['success_rate']:>9.1f} / {c['spl']:.2f}" for c in cells))
    return "\n".join(lines)


def bars_text(part: str, world: str, summaries: dict[str, dict[str, Any]]) -> list[str]:
    bar = BARS.get((part, world))
    if not bar:
        return []
    out = []
    for m, s in summaries.items():
        if m == "shortest":
            continue
        ok = all((s[k] <= v) if k == "false_find_rate" else (s[k] >= v) for k, v in bar.items())
        need = ", ".join(f"{k} {'<=' if k == 'false_find_rate' else '>='} {v:g}"
                         for k, v in bar.items())
        out.append(f"  bar ({need}): {m} {'met' if ok else 'NOT met'}")
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", choices=("a", "b", "ab"), default="ab")
    p.add_argument("--victims", type=int, default=None,
                   help="victims per plan (default: 50 in part a, 25 in part b)")
    p.add_argument("--buildings", type=int, default=20, help="generated buildings in part b")
    p.add_argument("--methods", default=None, help="comma-separated (default: all there are)")
    p.add_argument("--plans", default="missions/floorplan1.yaml,missions/floorplan2.yaml")
    p.add_argument("--worlds", default="clean,noisy")
    p.add_argument("--world-engine", choices=("fast", "sionna"), default="fast")
    p.add_argument("--policy-a", action="append", default=[], metavar="NAME=PATH",
                   help="the q_policy of part a's plan NAME (mission name)")
    p.add_argument("--policy-b", default=None, metavar="PATH",
                   help="the q_policy of part b (trained on a generated corpus)")
    p.add_argument("--train", action="store_true",
                   help="train the missing policies over random victims (timed)")
    p.add_argument("--train-episodes", type=int, default=None,
                   help="with --train: episodes (default: the trainer's preset)")
    p.add_argument("--corpus-per-kind", type=int, default=10,
                   help="with --train: generated training buildings per kind (seeds 0..)")
    p.add_argument("--held-out-seed", type=int, default=1000,
                   help="first seed of part b's generated buildings (never used in training)")
    p.add_argument("--buildings-dir", default=None, help="part b's mission files (*.yaml)")
    p.add_argument("--seed", type=int, default=0, help="seed of the victims and searchers")
    p.add_argument("--world-seed", type=int, default=1, help="seed of the world's draws")
    p.add_argument("--train-seed", type=int, default=0, help="seed of --train")
    p.add_argument("--drift", default="0", metavar="PCT,...",
                   help="odometry drift(s), %% of the distance flown (default 0: the truth)")
    p.add_argument("--out", default="bench/out/search", help="JSON and PNGs go here")
    args = p.parse_args()
    try:
        drifts = [float(x) for x in args.drift.split(",") if x.strip()]
    except ValueError:
        p.error(f"--drift: comma-separated percentages, got {args.drift!r}")
    if not drifts or any(not 0 <= d <= 100 for d in drifts):
        p.error(f"--drift: percentages in 0..100, got {args.drift!r}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()]
    if not worlds or any(w not in WORLDS for w in worlds):
        p.error(f"--worlds: choose from {', '.join(WORLDS)}")
    any_policy = bool(args.policy_a or args.policy_b or args.train)
    try:
        methods = resolve_methods(args.methods, any_policy, tuple(factory.SEARCHER_KINDS))
    except UsageError as exc:
        p.error(str(exc))
    from tqdm import tqdm

    report: dict[str, Any] = {"methods": methods, "seed": args.seed,
                              "world_seed": args.world_seed, "engine": args.world_engine,
                              "worlds": {w: WORLDS[w] for w in worlds}, "parts": {},
                              "training_s": {}}
    parts = parts_of(args, out, methods, report["training_s"],
                     n_a=args.victims or 50, n_b=args.victims or 25)
    for name, wall in report["training_s"].items():
        print(f"training {name}: {wall:.1f} s (over random victims, plan models included)")
    table: dict[tuple[str, str, float], dict[str, dict[str, Any]]] = {}
    for part, files, pol, n in parts:
        missions = [load_mission(f) for f in files]
        for world, drift in ((w, d) for w in worlds for d in drifts):
            runs: dict[str, list[SearchRun]] = {}
            per_plan: dict[str, Any] = {}
            t0 = time.perf_counter()
            tag = f"{part}-{world}" + (f"-drift{drift:g}" if drift else "")
            with tqdm(total=n * len(missions), desc=f"part {part} {world} drift {drift:g} %",
                      unit="victim", leave=False) as bar:
                for f, m in zip(files, missions, strict=True):
                    ev = run_world(m, n, world, methods, pol[str(f)], args, bar, drift)
                    for k, v in ev.runs.items():
                        runs.setdefault(k, []).extend(v)
                    per_plan[m.name] = ev.to_json()
                    plot_victims(ev, out / f"{tag}-{m.name}.png")
            summaries = {k: summarise_runs(v) for k, v in runs.items()}
            table[(part, world, drift)] = summaries
            decisions = {k: statistics.median([r.decision_ms_median for r in v])
                         for k, v in runs.items() if any(r.decisions for r in v)}
            print(f"\npart {part}, {world} ({WORLDS[world]}), odometry drift {drift:g} %: "
                  f"{len(missions)} plans x {n} victims, {time.perf_counter() - t0:.0f} s")
            print(format_summary(summaries))
            oracle = [ev["notes"]["cell_oracle"]["train_s_median"] for ev in per_plan.values()
                      if ev["notes"].get("cell_oracle", {}).get("train_s_median") is not None]
            if oracle:
                print(f"  cell_oracle training: median {statistics.median(oracle):.2f} s "
                      "per victim")
            print("  decision time per step, median (ms): " + ", ".join(
                f"{k} {v:.3f}" for k, v in decisions.items()))
            print("\n".join(bars_text(part, world, summaries)))
            report["parts"][tag] = {"drift_pct": drift,
                "plans": [m.name for m in missions], "victims_per_plan": n,
                "summary": summaries, "median_decision_ms": decisions, "per_plan": per_plan}
    if len(drifts) > 1:
        print("\n" + drift_table(table))
    js = out / "bench_search.json"
    js.write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(f"\nwrote {js} and the PNGs in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
