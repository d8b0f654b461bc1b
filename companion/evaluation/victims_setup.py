"""The setup of `companion eval MISSION --victims random:N ...`: flags, methods, searchers.

    companion eval MISSION [--policy g.npz] --victims random:N [--seed S] [--world-seed W]
                   [--methods q_policy,infotaxis,greedy,cell_oracle,shortest]
                   [--world-engine fast|sionna] [--shadowing-db X] [--rician-k-db K]
                   [--noise-db N] [--json J] [--plot PNG]

`--seed` draws the victims and seeds the searchers; `--world-seed` the world's shadowing,
fading and noise (never the training seed). Exit status: 0 when the first method's success
rate reaches `--min-success-rate`, 1 when not, 2 bad input (the message names the flag).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["MAX_UAVS", "SINGLE_PHONE", "UsageError", "add_flags", "format_phones_summary",
           "format_summary", "make_searchers", "parse_victims", "prepare", "resolve_methods",
           "training_seed"]


class UsageError(ValueError):
    """Bad command-line input; the message names the flag."""


MAX_UAVS = 16
SINGLE_PHONE = ("greedy",)
"""Methods without a belief per phone: not run with --per-search > 1."""


def add_flags(parser: argparse.ArgumentParser) -> None:
    """The flags of the unknown-victim evaluation (added to `companion eval`)."""
    g = parser.add_argument_group("unknown victims (docs/DESIGN.md section 9; with --victims)")
    g.add_argument("--victims", default=None, metavar="random:N",
                   help="draw N victim positions (seeded by --seed) among the free cells from "
                        "which the start is reachable and at least 10 m of path away, and "
                        "search for each with every method")
    g.add_argument("--world-seed", type=int, default=1, metavar="W",
                   help="seed of the world's shadowing field, fading and noise (victim k's "
                        "world: (W, k)); keep it apart from the training seed (default 1)")
    g.add_argument("--methods", default=None, metavar="A,B,...",
                   help="methods to run, comma-separated (default: q_policy when --policy "
                        "is given, every other searcher kind, cell_oracle, shortest)")
    g.add_argument("--world-engine", choices=("fast", "sionna"), default="fast",
                   help="propagation engine of the truth's mean map (sionna: Sionna RT)")
    g.add_argument("--shadowing-db", type=float, default=None, metavar="X",
                   help="the world's shadowing sigma in dB (default: the mission's)")
    g.add_argument("--shadowing-corr-m", type=float, default=None, metavar="M",
                   help="the world's shadowing correlation length in m (default: the mission's)")
    g.add_argument("--fading", choices=("none", "rician", "rayleigh"), default=None,
                   help="the world's per-reading fading (default: the mission's; rician when "
                        "--rician-k-db is given)")
    g.add_argument("--rician-k-db", type=float, default=None, metavar="K",
                   help="the world's Rician K factor in dB")
    g.add_argument("--noise-db", type=float, default=None, metavar="N",
                   help="the world's receiver noise std in dB (default: the mission's)")
    g.add_argument("--oracle-episodes", type=int, default=None, metavar="N",
                   help="training episodes of the cell oracle per victim (default 30000)")
    g.add_argument("--per-search", type=int, default=1, metavar="K",
                   help="victims per search (default 1): N searches of K phones each, at "
                        "least 5 m apart, whose frames collide on air; every method searches "
                        "for all of them at once")
    g.add_argument("--uavs", type=int, default=1, metavar="U",
                   help="a team of U drones (default 1): every belief method flies as a team "
                        "sharing one posterior per phone and, as the baseline, as U drones "
                        "that do not share (<method>_alone)")
    g.add_argument("--no-interference", action="store_true",
                   help="with --per-search K > 1: each phone on a carrier of its own, so that "
                        "no frame collides (what the collisions cost)")


def parse_victims(text: str) -> int:
    """`random:N` -> N (> 0); UsageError naming --victims otherwise."""
    kind, _, count = text.partition(":")
    if kind != "random" or not count:
        raise UsageError(f"--victims: expected random:N, got {text!r}")
    try:
        n = int(count)
    except ValueError:
        raise UsageError(f"--victims: N must be a whole number, got {count!r}") from None
    if n <= 0:
        raise UsageError(f"--victims: N must be > 0, got {n}")
    return n


def resolve_methods(text: str | None, policy: bool, kinds: tuple[str, ...]) -> tuple[str, ...]:
    """The methods `--methods` names (default: all; q_policy only with a policy), checked
    against the factory's searcher `kinds`; UsageError names the flag."""
    from companion.evaluation.victims import method_names

    known = method_names(kinds)
    if "q_policy" not in known:
        known = ("q_policy", *known)
    if text is None:
        out = [m for m in known if m != "q_policy" or policy]
    else:
        out = [m.strip() for m in text.split(",") if m.strip()]
        bad = [m for m in out if m not in known]
        if bad or not out:
            raise UsageError(f"--methods: unknown method(s) {', '.join(bad) or '(none)'} "
                             f"(known: {', '.join(known)})")
        if len(set(out)) != len(out):
            raise UsageError(f"--methods: a method is named twice in {text!r}")
    if "q_policy" in out and not policy:
        raise UsageError("--policy: method q_policy needs a policy (--policy g.npz)")
    if "q_policy" in out and "q" not in kinds:
        raise UsageError(f"--policy: the searcher factory has no q kind yet (kinds: "
                         f"{', '.join(kinds)}), so q_policy cannot run")
    return tuple(out)


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def format_summary(summaries: dict[str, dict[str, Any]]) -> str:
    """The terminal table, one row per method."""
    head = (f"{'method':12s} {'victims':>7s} {'success':>8s} {'false':>6s} {'no stop':>7s} "
            f"{'SPL':>6s} {'ratio':>6s} {'med steps':>9s} {'med path m':>10s} {'blocks':>6s} "
            f"{'pen':>3s} {'ms/dec':>7s}")
    lines = [head, "-" * len(head)]
    for m, s in summaries.items():
        lines.append(
            f"{m:12s} {s['n_searches']:7d} {s['success_rate']:8.1%} {s['false_find_rate']:6.1%} "
            f"{s['no_stop_rate']:7.1%} {s['spl']:6.3f} {_fmt(s['mean_ratio'], '6.3f'):>6s} "
            f"{s['median_steps']:9.1f} {s['median_path_m']:10.1f} {s['wall_blocks']:6d} "
            f"{s['wall_penetrations']:3d} {s['median_decision_ms']:7.3f}")
    return "\n".join(lines)


def format_phones_summary(summaries: dict[str, dict[str, Any]]) -> str:
    """The terminal table of a search for several phones, one row per method."""
    head = (f"{'method':12s} {'searches':>8s} {'found all':>9s} {'victims':>8s} {'false':>6s} "
            f"{'tour ratio':>10s} {'med steps':>9s} {'frames lost':>11s} {'blocks':>6s} "
            f"{'pen':>3s} {'ms/dec':>7s}")
    lines = [head, "-" * len(head)]
    for m, s in summaries.items():
        lines.append(
            f"{m:12s} {s['n_searches']:8d} {s['found_all_rate']:9.1%} "
            f"{s['victim_success_rate']:8.1%} {s['false_find_rate']:6.1%} "
            f"{_fmt(s['tour_ratio'], '10.3f'):>10s} {s['median_steps']:9.1f} "
            f"{s['frames_lost_rate']:11.2%} {s['wall_blocks']:6d} {s['wall_penetrations']:3d} "
            f"{s['median_decision_ms']:7.3f}")
    return "\n".join(lines)


def _world_settings(engine: str) -> Any:
    from rf_world.engines import engine_settings
    from rf_world.errors import EngineError

    ns = argparse.Namespace(engine=engine, sionna_rays=None, sionna_depth=None,
                            sionna_diffraction=False)
    try:
        return engine_settings(ns)
    except EngineError as exc:
        raise UsageError(f"--world-engine: {exc}") from exc


def make_searchers(mission: Any, plan: Any, methods: tuple[str, ...], draw: Any,
                   policy: Path | None) -> dict[str, Any]:
    """One factory searcher per method (not the oracle or the shortest path), each built on
    the mission with the world's draw settings as its radio model (what a team would assume),
    never the world's realisation (its seeds stay with the truth). UsageError names the flag."""
    from companion.policy import PolicyError
    from companion.search import factory

    model = mission.with_changes(radio={
        "shadowing": {"sigma_db": draw.sigma_db, "corr_m": draw.corr_m},
        "fading": draw.fading, "rician_k_db": draw.rician_k_db, "noise_db": draw.noise_db})
    searchers: dict[str, Any] = {}
    for m in methods:
        if m in ("cell_oracle", "shortest"):
            continue
        kind = "q" if m == "q_policy" else m
        try:
            s = factory.make_searcher(kind, model, policy=policy if kind == "q" else None,
                                      plan=plan)
        except (OSError, ValueError, PolicyError) as exc:
            flag = "--policy" if kind == "q" else "--methods"
            raise UsageError(f"{flag}: {m}: {exc}") from exc
        searchers[m] = (lambda s=s: s)
    return searchers


def prepare(args: argparse.Namespace) -> dict[str, Any]:
    """Everything the run needs, checked (UsageError / MissionError / PolicyError)."""
    import numpy as np

    from companion.evaluation.truth import WorldDraw
    from companion.evaluation.victims import draw_victims
    from companion.search import factory
    from companion.search.plan import KnownPlan
    from companion.training.cli import load_world_mission

    n = parse_victims(args.victims)
    k = getattr(args, "per_search", 1)
    if k < 1:
        raise UsageError(f"--per-search: K must be >= 1, got {k}")
    uavs = getattr(args, "uavs", 1)
    if not 1 <= uavs <= MAX_UAVS:
        raise UsageError(f"--uavs: U must be in 1..{MAX_UAVS}, got {uavs}")
    if args.oracle_episodes is not None and args.oracle_episodes <= 0:
        raise UsageError(f"--oracle-episodes: must be > 0, got {args.oracle_episodes}")
    kinds = tuple(factory.SEARCHER_KINDS)
    methods = resolve_methods(args.methods, bool(args.policy), kinds)
    if uavs > 1:  # a team flies the belief searchers only
        methods = tuple(m for m in methods if m not in ("cell_oracle", "shortest"))
    if k > 1 or uavs > 1:  # several phones: the searchers that keep a belief to copy per phone
        if args.methods is None:
            methods = tuple(m for m in methods if m not in SINGLE_PHONE)
        elif any(m in SINGLE_PHONE for m in methods):
            raise UsageError(f"--methods: {', '.join(m for m in methods if m in SINGLE_PHONE)}"
                             " keeps no belief and cannot search for several phones "
                             "(--per-search > 1); leave it out")
    settings = _world_settings(args.world_engine)
    mission = load_world_mission(args)
    try:
        draw = WorldDraw.of(mission, sigma_db=args.shadowing_db, corr_m=args.shadowing_corr_m,
                            fading=args.fading, rician_k_db=args.rician_k_db,
                            noise_db=args.noise_db)
    except ValueError as exc:
        raise UsageError(f"--shadowing-db/--noise-db/--shadowing-corr-m: {exc}") from exc
    plan = KnownPlan.of(mission)
    try:
        if k == 1 and uavs == 1:
            victims: Any = draw_victims(plan, n, np.random.default_rng(args.seed))
        else:
            from companion.evaluation.several import draw_victim_sets

            victims = draw_victim_sets(plan, n, k, np.random.default_rng(args.seed))
    except ValueError as exc:
        raise UsageError(f"--victims/--per-search: {exc}") from exc
    searchers = make_searchers(mission, plan, methods, draw,
                               Path(args.policy) if args.policy else None)
    if not methods:
        raise UsageError("--methods: a team (--uavs > 1) flies the belief searchers; none named")
    return {"mission": mission, "plan": plan, "victims": victims, "methods": methods, "k": k,
            "uavs": uavs,
            "draw": draw, "settings": settings, "searchers": searchers}


def training_seed(policy: Path) -> int | None:
    """The seed a policy file records (None when it cannot be read: the load reports that)."""
    import numpy as np

    try:
        with np.load(policy, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
        seed = meta.get("seed", meta.get("hyper", {}).get("seed"))
        return int(seed) if seed is not None else None
    except (OSError, ValueError, KeyError, TypeError):
        return None
