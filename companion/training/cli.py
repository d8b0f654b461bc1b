"""`companion train MISSION_OR_DIR --out q.npz ...`: train a Q-policy offline and write it.

One command for both settings. `--victims mission` (the paper's): a cell policy for the
mission's one victim; every `TrainConfig` field is a flag whose help is the field's docstring,
and a flag left out takes the mission's `training` section, then the algorithm's preset.
`--antenna` and `--frequency-hz` change the simulated world itself (the policy records the
changed mission). `--victims random`: one table over victims drawn per episode, on one mission
or a directory of them (a corpus of buildings, e.g. from `rf-world generate`); `--episodes`,
`--seed` and `--encoder` apply (`companion.search.training.RandomVictimsConfig`), the other
training flags are refused. Either prints every setting it uses before it starts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from companion.training.config import ALGORITHMS, TrainConfig, field_docs

__all__ = ["apply_world_flags", "configure", "load_world_mission", "run"]

_SPECIAL = {"starts": ("mission", "random"), "algorithm": tuple(ALGORITHMS),
            "reading": ("flown_heading", "best_heading")}


def _bool(text: str) -> bool:
    if text.lower() in ("1", "true", "yes", "on"):
        return True
    if text.lower() in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def add_world_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--antenna", choices=("omni", "directional"), default=None,
                        help="the drone's receiver antenna (default: the mission's)")
    parser.add_argument("--frequency-hz", type=float, default=None, metavar="F",
                        help="the victim's transmit frequency in Hz (default: the mission's)")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mission", metavar="MISSION_OR_DIR",
                        help="mission YAML file (with --victims random also a directory of them)")
    parser.add_argument("--victims", choices=("mission", "random"), default="mission",
                        help="mission: the paper's setting, the mission's one victim (cell "
                             "policy); random: a victim drawn per episode (belief policy)")
    parser.add_argument("--out", default="q.npz", metavar="Q_NPZ",
                        help="policy file to write (default: q.npz)")
    parser.add_argument("--curve", default=None, metavar="PNG",
                        help="learning-curve PNG (default: next to --out, *.curve.png)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_world_flags(parser)
    docs = field_docs(TrainConfig)
    group = parser.add_argument_group("training (default: the mission's training section, "
                                      "then the algorithm's preset)")
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        kind: Any = {int: int, float: float, bool: _bool, str: str}[
            {"int": int, "float": float, "bool": bool, "str": str}[str(f.type)]]
        kwargs: dict[str, Any] = {"type": kind, "default": None, "help": docs.get(f.name, "")}
        if f.name in _SPECIAL:
            kwargs["choices"] = _SPECIAL[f.name]
        if kind is _bool:
            kwargs["metavar"] = "{true,false}"
        elif f.name not in _SPECIAL:
            kwargs["metavar"] = {int: "N", float: "X", str: "NAME"}[kind]
        group.add_argument(flag, dest=f"cfg_{f.name}", **kwargs)


def apply_world_flags(mission: Any, antenna: str | None, frequency_hz: float | None) -> Any:
    changes: dict[str, Any] = {}
    if antenna is not None:
        changes["uav"] = {"receiver": {"antenna": {"pattern": antenna}}}
    if frequency_hz is not None:
        changes["victim"] = {"frequency_hz": frequency_hz}
    return mission.with_changes(**changes) if changes else mission


def load_world_mission(args: argparse.Namespace) -> Any:
    """The mission of MISSION with --antenna/--frequency-hz applied (MissionError if bad)."""
    from rf_world.mission import load_mission

    mission = load_mission(args.mission)
    return apply_world_flags(mission, args.antenna, args.frequency_hz)


def run(args: argparse.Namespace) -> int:
    from rf_world.errors import RfWorldError

    if args.victims == "random":
        return _run_random_victims(args)

    try:
        mission = load_world_mission(args)
        overrides = {k[4:]: v for k, v in vars(args).items() if k.startswith("cfg_")}
        config = TrainConfig.from_mission(mission, **overrides)
    except (RfWorldError, ValueError) as exc:
        print(f"companion train: {exc}", file=sys.stderr)
        return 2
    return main(config, mission, Path(args.out),
                Path(args.curve) if args.curve else None, progress=not args.no_progress)


def main(config: TrainConfig, mission: Any, out: Path, curve: Path | None,
         progress: bool = True) -> int:
    import contextlib

    from companion.policy import save_policy
    from companion.training.curve import plot_learning_curve
    from companion.training.trainer import train
    from companion.training.world import SimWorld
    from rf_world.errors import RfWorldError
    from sar_common.progress import progress as progress_bar

    print(f"companion train: mission {mission.name} (sha256 {mission.sha256[:12]}...), "
          f"receiver {mission.uav.receiver.antenna.pattern}, "
          f"{mission.victim.frequency_hz / 1e9:g} GHz")
    for key, value in config.hyper().items():
        print(f"  {key:24s} {value}")
    try:
        world = SimWorld.build(mission)
    except (RfWorldError, ValueError) as exc:
        print(f"companion train: {exc}", file=sys.stderr)
        return 2
    print(f"  {'grid':24s} {world.grid.spec.ny} x {world.grid.spec.nx} cells, "
          f"{int(world.grid.free.sum())} free, {int(world.found.sum())} found, "
          f"threshold {world.threshold_dbm:.2f} dBm")
    bar_cm = progress_bar(total=config.episodes, desc="train", unit="ep") if progress \
        else contextlib.nullcontext(None)
    with bar_cm as bar:
        result = train(config, mission, world=world,
                       progress=None if bar is None else bar.update)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_policy(out, result.policy)
    curve = curve or out.with_suffix(".curve.png")
    plot_learning_curve(result.steps, result.returns, result.found, curve,
                        title=f"{mission.name}, {config.algorithm}, starts {config.starts}")
    print(f"trained {config.episodes} episodes in {result.wall_s:.3f} s "
          f"(JIT compile/cache load {result.compile_s:.2f} s, not counted): "
          f"{result.updates} Q-updates, {result.updates_per_s / 1e6:.1f} M/s; "
          f"victim found in {result.found.mean():.1%} of episodes")
    print(f"wrote {out} and {curve}")
    return 0


_RANDOM_FLAGS = {"episodes", "seed", "encoder"}


def _missions(path: Path) -> list[Any]:
    from rf_world.mission import load_mission

    if path.is_dir():
        files = sorted(path.glob("*.yaml"))
        if not files:
            raise ValueError(f"{path}: no *.yaml mission files in this directory")
        return [load_mission(f) for f in files]
    return [load_mission(path)]


def _run_random_victims(args: argparse.Namespace) -> int:
    from companion.search.features import ENCODERS
    from companion.search.training import (
        RandomVictimsConfig,
        save_random_policy,
        train_random_victims,
    )
    from companion.training.curve import plot_find_rates
    from rf_world.errors import RfWorldError

    given = {k[4:]: v for k, v in vars(args).items() if k.startswith("cfg_") and v is not None}
    extra = sorted(set(given) - _RANDOM_FLAGS)
    if extra:
        flags = ", ".join("--" + k.replace("_", "-") for k in extra)
        print(f"companion train: {flags} apply to --victims mission only", file=sys.stderr)
        return 2
    encoder = given.get("encoder", "descent")
    if encoder not in ENCODERS:
        print(f"companion train: --encoder with --victims random is one of "
              f"{', '.join(ENCODERS)}, got {encoder!r}", file=sys.stderr)
        return 2
    try:
        missions = _missions(Path(args.mission))
        config = RandomVictimsConfig(episodes=given.get("episodes", 6000),
                                     seed=given.get("seed", 0), encoder=encoder)
    except (RfWorldError, ValueError, OSError) as exc:
        print(f"companion train: {exc}", file=sys.stderr)
        return 2
    names = ", ".join(m.name for m in missions[:5]) + (", ..." if len(missions) > 5 else "")
    print(f"companion train: victims random, {len(missions)} mission(s) ({names})")
    for key, value in config.to_meta().items():
        print(f"  {key:24s} {value}")
    try:
        policy = train_random_victims(missions, config, progress=not args.no_progress)
    except (RfWorldError, ValueError, OSError) as exc:
        print(f"companion train: {exc}", file=sys.stderr)
        return 2
    out = save_random_policy(policy, args.out)
    curve = plot_find_rates(policy.outcomes,
                            Path(args.curve) if args.curve else out.with_suffix(".curve.png"))
    m = policy.meta
    print(json.dumps({"policy": str(out), "curve": str(curve), "missions": len(missions),
                      "episodes": m["episodes"], "encoder": m["encoder"],
                      "training_wall_s": m["training_wall_s"],
                      "final_found_rate": m["final_found_rate"],
                      "final_false_rate": m["final_false_rate"]}))
    return 0
