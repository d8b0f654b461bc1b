"""`companion reproduce [--out DIR] [--seeds N]`: its arguments and exit status."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from companion.reproduce.report import main

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="docs/reproduce", metavar="DIR",
                        help="directory of the report (README.md and PNGs)")
    parser.add_argument("--seeds", type=int, default=3,
                        help="training seeds per ablation variant")


def run(args: argparse.Namespace) -> int:
    from rf_world.errors import RfWorldError

    try:
        return main(Path(args.out), seeds=args.seeds)
    except RfWorldError as exc:
        print(f"companion reproduce: {exc}", file=sys.stderr)
        return 2
