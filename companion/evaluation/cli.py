"""`companion eval MISSION --policy q.npz`: fly a policy in the simulated world and measure it.

Exit status: 0 the victim was found (from every evaluated start, or from at least
`--min-success-rate` of them), 1 the search failed, 2 bad input (mission, policy, mismatch).
With `--victims random:N` it measures searches for victims at unknown positions instead
(`unknown_cli`, docs/DESIGN.md section 9).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["configure", "format_table", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    from companion.evaluation.unknown_cli import add_flags as add_unknown_flags
    from companion.training.cli import add_world_flags

    parser.add_argument("mission", metavar="MISSION", help="mission YAML file")
    parser.add_argument("--policy", default=None, metavar="Q_NPZ",
                        help="policy file (q.npz); with --victims, the q_policy method's")
    parser.add_argument("--starts", choices=("mission", "all"), default="mission",
                        help="mission: uav.start and search.eval_starts; all: every free cell "
                             "from which the victim can be reached")
    parser.add_argument("--json", default=None, metavar="PATH", help="write the figures as JSON")
    parser.add_argument("--plot", default=None, metavar="PNG",
                        help="write the trajectories over the heat map")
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


def run(args: argparse.Namespace) -> int:
    from companion.evaluation.evaluate import evaluate
    from companion.evaluation.plot import plot_evaluation
    from companion.policy import PolicyError, load_policy
    from companion.training.cli import load_world_mission
    from companion.training.trainer import expectation_for
    from companion.training.world import SimWorld
    from rf_world.errors import RfWorldError

    if args.victims is not None:
        from companion.evaluation.unknown_cli import run as run_unknown

        return run_unknown(args)
    if args.policy is None:
        print("companion eval: --policy is required (unless --victims is given)",
              file=sys.stderr)
        return 2
    try:
        mission = load_world_mission(args)
        policy = load_policy(args.policy, expect=expectation_for(mission))
        world = SimWorld.build(mission)
    except (RfWorldError, PolicyError, ValueError) as exc:
        print(f"companion eval: {exc}", file=sys.stderr)
        return 2
    ev = evaluate(world, policy, args.starts, seed=args.seed, baselines=not args.no_baselines)
    print(f"companion eval: {mission.name}, policy {args.policy} ({policy.meta.algorithm}, "
          f"{policy.meta.episodes} episodes, starts {policy.meta.extra.get('starts', '?')}), "
          f"threshold {world.threshold_dbm:.2f} dBm, found = reading at the heading flown")
    print(format_table(ev, per_start=args.starts == "mission"))
    print("ratio = path / shortest path to the nearest found cell (docs/DESIGN.md section 9); "
          "to opt. = path / shortest path that ends with a found reading at the heading flown")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(ev.to_json(), indent=1), encoding="utf-8")
        print(f"wrote {args.json}")
    if args.plot:
        plot_evaluation(ev, args.plot)
        print(f"wrote {args.plot}")
    s = ev.summaries["q_policy"]
    return 0 if s.success_rate >= args.min_success_rate and s.n_starts > 0 else 1
