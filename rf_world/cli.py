"""`rf-world`: RSS maps and heat maps of a mission; `serve` runs the emulated receiver;
`generate` writes missions of generated buildings.

Exit status: 0 done, 2 bad input (the message names the file, key or flag).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rf_world.engines import add_engine_args, engine_settings
from rf_world.errors import EngineError, MapError, MissionError
from sar_common.argv import glue_values

__all__ = ["main"]

FREQUENCIES_HZ = (2.4e9, 5.0e9)


def _map_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("map", help="RSS map .npz and heat-map PNGs of a mission",
                       description="Compute the mission's RSS map (cached by mission hash) and "
                                   "write it as .npz with heat maps at 2.4 and 5 GHz for an "
                                   "omni and a directional (best heading) receiver.")
    p.add_argument("mission", type=Path, help="mission YAML file")
    p.add_argument("--out", type=Path, default=Path("out"),
                   help="output directory (default: ./out)")
    p.add_argument("--cache-dir", type=Path, default=None,
                   help="map cache (default: $SAR_CACHE_DIR or ~/.cache/uav-rf-sar/maps)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_engine_args(p)


def _generate_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    kinds = ("office", "hospital", "warehouse")  # rf_world.generate.KINDS (imported lazily)
    p = sub.add_parser("generate", help="mission files of generated buildings, with PNGs",
                       description="Write buildings of KIND as mission YAML files with a PNG "
                                   "of each plan: seeds N .. N+K-1, files <kind>-s<seed>.yaml "
                                   "and .png. The same seed gives the same file.")
    p.add_argument("kind", metavar="KIND", choices=kinds, help=f"one of {', '.join(kinds)}")
    p.add_argument("--seed", type=int, required=True, help="seed of the first building (>= 0)")
    p.add_argument("--count", type=int, default=1, help="how many buildings (default: 1)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--victims", type=int, default=1, metavar="K",
                   help="phones per building, at least 5 m apart, ids phone-1 .. phone-K "
                        "(default: 1, the one-victim mission; K > 1 names files "
                        "<kind>-s<seed>-k<K>)")


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rf-world", description="RSS maps and heat maps of a mission; the emulated receiver.")
    sub = parser.add_subparsers(dest="command", required=True)
    _map_parser(sub)
    _generate_parser(sub)
    # Listed for --help only; `serve` is dispatched before this parser runs (lazy import).
    sub.add_parser("serve", help="the emulated RF receiver over Zenoh "
                                 "(see rf-world serve --help)", add_help=False)
    return parser


def run_map(mission_path: Path, out_dir: Path, *, cache_dir: Path | None = None,
            progress: bool = True, engine: str = "fast", settings: Any = None) -> list[Path]:
    """Write the mission's map and the heat-map variants into `out_dir`; return the files."""
    from rf_world.maps import map_for, plot_heatmap, save_map
    from rf_world.mission import load_mission

    mission = load_mission(mission_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    eng = {"engine": engine, "engine_settings": settings}
    written = [save_map(map_for(mission, cache_dir, progress=progress, **eng),
                        out_dir / f"{mission.name}.npz")]
    variants = []
    for f in FREQUENCIES_HZ:
        for rx in ("omni", "directional"):
            variants.append((f, rx, mission.with_changes(
                victim={"frequency_hz": f}, uav={"receiver": {"antenna": {"pattern": rx}}})))
    bar = None
    if progress:
        from sar_common.progress import progress as progress_bar

        bar = progress_bar(total=len(variants), desc="heat maps", unit="map", file=sys.stderr)
    for f, rx, variant in variants:
        rss_map = map_for(variant, cache_dir, progress=False, **eng)
        stem = f"{mission.name}-{f / 1e9:g}ghz-{rx}"
        written.append(save_map(rss_map, out_dir / f"{stem}.npz"))
        written.append(plot_heatmap(variant, rss_map, out_dir / f"{stem}.png", heading="best"))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return written


def _serve(argv: Sequence[str]) -> int:
    from rf_world import serve  # lazy: pulls in Zenoh, only wanted by this command

    parser = argparse.ArgumentParser(prog="rf-world serve",
                                     description="The emulated RF receiver: RSS over Zenoh.")
    serve.configure(parser)
    args = parser.parse_args(serve.victim_argv(argv))
    return int(serve.run(args))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `rf-world` console script."""
    args_in = glue_values(list(sys.argv[1:] if argv is None else argv), ("--victim",))
    try:
        if args_in and args_in[0] == "serve":
            return _serve(args_in[1:])
        args = _build_parser().parse_args(args_in)
        if args.command == "map":
            t0 = time.monotonic()
            settings = engine_settings(args)
            files = run_map(args.mission, args.out, cache_dir=args.cache_dir,
                            progress=not args.no_progress and sys.stderr.isatty(),
                            engine=args.engine, settings=settings)
            for f in files:
                print(f)
            print(f"rf-world: {len(files)} files in {time.monotonic() - t0:.1f} s",
                  file=sys.stderr)
            return 0
        if args.command == "generate":
            from rf_world.generate import GenerateError, write_buildings

            try:
                files = write_buildings(args.kind, args.seed, args.count, args.out,
                                        victims=args.victims)
            except GenerateError as exc:
                print(f"rf-world generate: {exc}", file=sys.stderr)
                return 2
            for f in files:
                print(f)
            return 0
        return 2  # pragma: no cover - argparse requires a command
    except (MissionError, MapError, EngineError) as exc:
        print(f"rf-world: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"rf-world: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
