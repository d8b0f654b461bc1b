"""`companion` command line: one sub-command per module, imported only when used.

The flight path (`fly`) must not import rf_world, so nothing here imports the training or
simulation modules at start-up. Each sub-command module exposes `configure(parser)` and
`run(args) -> int` (exit status: 0 done, 1 search failed or aborted, 2 bad input).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from sar_common.argv import glue_values

_COMMANDS: dict[str, tuple[str, str]] = {
    "train": ("companion.training.cli", "train a Q-policy offline on the simulated RF map"),
    "eval": ("companion.evaluation.cli", "fly a policy in the simulated world and measure it"),
    "reproduce": ("companion.reproduce", "rerun the paper's comparisons into a Markdown report"),
    "fly": ("companion.flight.cli", "fly the search on a vehicle: MAVLink, Zenoh RSS, MQTT"),
    "sil": ("companion.sil", "the whole software-in-the-loop stack in one command"),
    "ground": ("companion.ground.cli", "the rescue team's live view of the search in a "
                                       "browser: plan, drones, belief, victims, commands"),
    "secure-files": ("companion.secure.cli", "make the CA, passwords, ACL, Zenoh configs and "
                                             "MAVLink key of a secured run"),
}


def build_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, str | None]:
    parser = argparse.ArgumentParser(prog="companion", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == wanted:
            importlib.import_module(module).configure(p)
    return parser, wanted


def main(argv: list[str] | None = None) -> int:
    argv = glue_values(list(sys.argv[1:] if argv is None else argv), ("--victim",))
    parser, wanted = build_parser(argv)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    module = importlib.import_module(_COMMANDS[args.command][0])
    try:
        return int(module.run(args))
    except KeyboardInterrupt:
        print("companion: interrupted", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
