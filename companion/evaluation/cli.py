"""`companion eval MISSION --policy q.npz`: fly a policy in the simulated world and measure it.

Exit status: 0 the victim was found (from every evaluated start, or from at least
`--min-success-rate` of them), 1 the search failed, 2 bad input (mission, policy, mismatch).
With `--victims random:N` it measures searches for victims at unknown positions instead
(`victims_setup`, `victims`; docs/DESIGN.md section 9). Both go through one `run`: a header,
the evaluation, its table and notes, the JSON (one shape: `summary` names the main method,
`methods` holds every method's), the picture, the exit status of the main method.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["configure", "format_table", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    from companion.evaluation.victims_setup import add_flags as add_unknown_flags
    from companion.training.cli import add_world_flags

    parser.add_argument("mission", metavar="MISSION", help="mission YAML file")
    parser.add_argument("--policy", default=None, metavar="Q_NPZ",
                        help="policy file (q.npz); with --victims, the q_policy method's")
    parser.add_argument("--starts", choices=("mission", "all"), default="mission",
                        help="mission: uav.start and search.eval_starts; all: every free cell "
                             "from which the victim can be reached")
    parser.add_argument("--json", default=None, metavar="PATH", help="write the figures as JSON")
    parser.add_argument("--plot", default=None, metavar="PNG",
                        help="write a picture: the trajectories over the heat map (mission "
                             "starts); with --victims, every victim found, falsely found or "
                             "missed, one panel per method")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the random replacement after a wall block; with "
                             "--victims, also of the victims drawn and the searchers")
    parser.add_argument("--min-success-rate", type=float, default=1.0, metavar="R",
                        help="exit 0 when at least this fraction of starts found the victim")
    parser.add_argument("--no-baselines", action="store_true",
                        help="fly only the policy (not greedy RSS ascent and the shortest path)")
    add_world_flags(parser)
    add_unknown_flags(parser)


def _fmt(v: Any, spec: str = ".2f") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def format_table(ev: Any, per_start: bool) -> str:
    """The terminal table: per start (mission starts) and a summary per method."""
    lines = []
    if per_start:
        head = (f"{'method':11s} {'start (m)':>12s} {'found':>5s} {'steps':>5s} {'path m':>8s} "
                f"{'short m':>8s} {'ratio':>6s} {'SPL':>5s} {'blocks':>6s} {'pen':>3s} "
                f"{'flight s':>8s} {'cpu ms':>7s}  outcome")
        lines += [head, "-" * len(head)]
        for method, rows in ev.rows.items():
            for r in rows:
                lines.append(
                    f"{method:11s} {f'({r.start_xy[0]:g}, {r.start_xy[1]:g})':>12s} "
                    f"{_fmt(r.success):>5s} {r.steps:5d} {r.path_m:8.2f} {r.shortest_m:8.2f} "
                    f"{_fmt(r.ratio, '.3f'):>6s} {r.spl:5.3f} {r.wall_blocks:6d} "
                    f"{r.wall_penetrations:3d} {r.flight_time_s:8.1f} "
                    f"{r.compute_s * 1e3:7.2f}  {r.outcome}")
        lines.append("")
    head = (f"{'summary':11s} {'starts':>6s} {'success':>8s} {'mean ratio':>10s} "
            f"{'max ratio':>9s} {'to opt.':>7s} {'SPL':>6s} {'steps':>7s} {'path m':>8s} "
            f"{'blocks':>7s} {'pen':>4s} {'cpu s':>7s}")
    lines += [head, "-" * len(head)]
    for method, s in ev.summaries.items():
        lines.append(f"{method:11s} {s.n_starts:6d} {s.success_rate:8.2%} "
                     f"{_fmt(s.mean_ratio, '.4f'):>10s} {_fmt(s.max_ratio, '.3f'):>9s} "
                     f"{_fmt(s.mean_ratio_to_optimum, '.4f'):>7s} {s.spl:6.4f} "
                     f"{s.mean_steps:7.1f} {s.mean_path_m:8.2f} {s.wall_blocks:7d} "
                     f"{s.wall_penetrations:4d} {s.compute_s:7.3f}")
    return "\n".join(lines)


@dataclass(frozen=True)
class _Job:
    """One evaluation to run: its header line, the run itself, and how its result is shown."""

    header: str
    evaluate: Callable[[], Any]
    table: Callable[[Any], str]
    notes: Callable[[Any], list[str]]
    plot: Callable[[Any, str], Any]
    main_rate: Callable[[Any], float | None]


def run(args: argparse.Namespace) -> int:
    """The one evaluation path: mission starts (known victim) or `--victims random:N`."""
    from companion.evaluation.victims_setup import UsageError
    from companion.policy import PolicyError
    from rf_world.errors import RfWorldError

    try:
        job = _victims_job(args) if args.victims is not None else _starts_job(args)
    except (UsageError, RfWorldError, PolicyError, ValueError) as exc:
        print(f"companion eval: {exc}", file=sys.stderr)
        return 2
    print(job.header)
    try:
        ev = job.evaluate()
    except RfWorldError as exc:
        print(f"companion eval: {exc}", file=sys.stderr)
        return 2
    print(job.table(ev))
    for line in job.notes(ev):
        print(line)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(ev.to_json(), indent=1), encoding="utf-8")
        print(f"wrote {args.json}")
    if args.plot:
        job.plot(ev, args.plot)
        print(f"wrote {args.plot}")
    rate = job.main_rate(ev)
    return 0 if rate is not None and rate >= args.min_success_rate else 1


def _starts_job(args: argparse.Namespace) -> _Job:
    """The known victim (the paper's setting) from the mission's starts or every free cell."""
    from companion.evaluation.plot import plot_evaluation
    from companion.evaluation.starts import evaluate
    from companion.policy import load_policy
    from companion.training.cli import load_world_mission
    from companion.training.trainer import expectation_for
    from companion.training.world import SimWorld

    if args.policy is None:
        raise ValueError("--policy is required (unless --victims is given)")
    mission = load_world_mission(args)
    policy = load_policy(args.policy, expect=expectation_for(mission))
    world = SimWorld.build(mission)
    trained_from = policy.meta.extra.get("starts", "?")
    header = (f"companion eval: {mission.name}, policy {args.policy} ({policy.meta.algorithm}, "
              f"{policy.meta.episodes} episodes, starts {trained_from}), threshold "
              f"{world.threshold_dbm:.2f} dBm, found = reading at the heading flown")

    def notes(ev: Any) -> list[str]:
        out = ["ratio = path / shortest path to the nearest found cell (docs/DESIGN.md section "
               "9); to opt. = path / shortest path that ends with a found reading at the "
               "heading flown"]
        start = world.mission_start
        missed = [r for r, f in zip(ev.rows["q_policy"], ev.flights["q_policy"], strict=True)
                  if not r.success and f.start != start]
        if missed and trained_from == "mission":
            out.append(f"the policy was trained from uav.start only (starts: mission), and "
                       f"{len(missed)} other start(s) failed ({missed[0].outcome}): a cell "
                       "policy knows the way from where it learnt it. Train with --starts "
                       "random to search from anywhere")
        return out

    def main_rate(ev: Any) -> float | None:
        s = ev.summaries["q_policy"]
        return s.success_rate if s.n_starts > 0 else None

    return _Job(
        header=header,
        evaluate=lambda: evaluate(world, policy, args.starts, seed=args.seed,
                                  baselines=not args.no_baselines),
        table=lambda ev: format_table(ev, per_start=args.starts == "mission"),
        notes=notes, plot=plot_evaluation, main_rate=main_rate)


def _victims_job(args: argparse.Namespace) -> _Job:
    """Victims nobody knows the place of, drawn at random: every method searches for each."""
    from companion.evaluation.plot import plot_victims
    from companion.evaluation.victims import evaluate_unknown
    from companion.evaluation.victims_setup import format_summary, prepare, training_seed
    from sar_common.progress import progress as progress_bar

    p = prepare(args)
    if p["uavs"] > 1:
        return _team_job(args, p)
    if p["k"] > 1:
        return _phones_job(args, p)
    mission, draw = p["mission"], p["draw"]
    if args.policy and training_seed(Path(args.policy)) == args.world_seed:
        print(f"companion eval: warning: --world-seed {args.world_seed} is the policy's "
              "training seed; give the world a seed of its own", file=sys.stderr)
    header = (f"companion eval: {mission.name}, {len(p['victims'])} random victims (seed "
              f"{args.seed}), world seed {args.world_seed}, engine {args.world_engine}, "
              f"shadowing {draw.sigma_db:g} dB, fading {draw.fading}"
              f"{f' (K {draw.rician_k_db:g} dB)' if draw.fading == 'rician' else ''}, "
              f"noise {draw.noise_db:g} dB; methods {', '.join(p['methods'])}")

    def evaluate() -> Any:
        with progress_bar(total=len(p["victims"]), desc="victims", unit="victim",
                          leave=False) as bar:
            return evaluate_unknown(
                mission, p["victims"], searchers=p["searchers"], methods=p["methods"],
                seed=args.seed, world_seed=args.world_seed, draw=draw,
                engine=args.world_engine, engine_settings=p["settings"], plan=p["plan"],
                oracle_episodes=args.oracle_episodes, progress=bar.update)

    def notes(ev: Any) -> list[str]:
        out = []
        lacking = ev.notes.get("victims_without_threshold_cell", [])
        if lacking:
            out.append(f"{len(lacking)} of {len(ev.victims)} victims have no free cell whose "
                       f"local mean reaches the threshold ({ev.threshold_dbm:.1f} dBm) in "
                       "their world")
        out.append("success = declared within found_radius_m of the victim; false = declared "
                   "elsewhere; no stop = never declared within search.max_steps; ratio = "
                   "path / shortest path to the nearest truly-found cell, over successes")
        return out

    return _Job(header=header, evaluate=evaluate,
                table=lambda ev: format_summary(ev.summaries()), notes=notes,
                plot=plot_victims,
                main_rate=lambda ev: ev.summaries()[ev.methods[0]]["success_rate"])


def _phones_job(args: argparse.Namespace, p: dict[str, Any]) -> _Job:
    """N searches of K victims each (`--per-search K`): every method finds every phone."""
    from companion.evaluation.plot import plot_phones
    from companion.evaluation.several_eval import evaluate_phones
    from companion.evaluation.victims_setup import format_phones_summary
    from sar_common.progress import progress as progress_bar

    mission, draw, sets = p["mission"], p["draw"], p["victims"]
    header = (f"companion eval: {mission.name}, {len(sets)} searches of {p['k']} random "
              f"victims (seed {args.seed}), world seed {args.world_seed}, engine "
              f"{args.world_engine}, shadowing {draw.sigma_db:g} dB, fading {draw.fading}, "
              f"noise {draw.noise_db:g} dB, interference "
              f"{'off' if args.no_interference else 'on'}; methods {', '.join(p['methods'])}")

    def evaluate() -> Any:
        with progress_bar(total=len(sets), desc="searches", unit="search", leave=False) as bar:
            return evaluate_phones(
                mission, sets, searchers=p["searchers"], methods=p["methods"],
                seed=args.seed, world_seed=args.world_seed, draw=draw,
                engine=args.world_engine, engine_settings=p["settings"], plan=p["plan"],
                oracle_episodes=args.oracle_episodes,
                interference=not args.no_interference, progress=bar.update)

    def notes(ev: Any) -> list[str]:
        return ["found all = every victim of the search declared within found_radius_m of "
                "it; false = declarations elsewhere, per victim; tour ratio = path / shortest "
                "tour from the start through every victim's found disc (exact), over the "
                "searches that found all; frames lost = frames lost to collisions"]

    return _Job(header=header, evaluate=evaluate,
                table=lambda ev: format_phones_summary(ev.summaries()), notes=notes,
                plot=plot_phones,
                main_rate=lambda ev: ev.summaries()[ev.methods[0]]["found_all_rate"])


def _team_job(args: argparse.Namespace, p: dict[str, Any]) -> _Job:
    """A team of U drones (`--uavs U`), sharing and not sharing, N searches of K victims."""
    from companion.evaluation.team_eval import evaluate_team, format_team_summary
    from sar_common.progress import progress as progress_bar

    mission, draw, sets = p["mission"], p["draw"], p["victims"]
    header = (f"companion eval: {mission.name}, a team of {p['uavs']} drones, {len(sets)} "
              f"searches of {p['k']} random victims (seed {args.seed}), world seed "
              f"{args.world_seed}, shadowing {draw.sigma_db:g} dB, fading {draw.fading}, "
              f"noise {draw.noise_db:g} dB; methods {', '.join(p['methods'])} (and each alone)")

    def evaluate() -> Any:
        with progress_bar(total=len(sets), desc="searches", unit="search", leave=False) as bar:
            return evaluate_team(mission, sets, searchers=p["searchers"], methods=p["methods"],
                                 uavs=p["uavs"], seed=args.seed, world_seed=args.world_seed,
                                 draw=draw, plan=p["plan"], engine=args.world_engine,
                                 engine_settings=p["settings"], progress=bar.update)

    def notes(ev: Any) -> list[str]:
        return ["time to all = sim time of the declaration that completed the victims found "
                "(median; a search that missed one counts its budget); <method>_alone: the "
                "same drones without sharing; near misses = two drones closer than 2 x "
                "uav.radius_m; holds = moves refused to keep them apart"]

    def plot(ev: Any, path: str) -> Any:
        from companion.evaluation.plot import plot_team

        return plot_team(ev, path)

    return _Job(header=header, evaluate=evaluate,
                table=lambda ev: format_team_summary(ev.summaries()), notes=notes, plot=plot,
                main_rate=lambda ev: ev.summaries()[ev.methods[0]]["found_all_rate"])
