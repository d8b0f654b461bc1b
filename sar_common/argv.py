"""Command-line values that argparse would take for flags: `--victim -5,5`.

argparse reads a token that starts with `-` as an option unless it looks like one negative
number, so `--victim -5,5` (a point west of the plan's origin, or a typo the plan check should
name) fails with "expected one argument". `glue_values` turns such a pair into `--victim=-5,5`
before parsing.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["glue_values"]

_COORDS = re.compile(r"-[0-9.]+(?:[eE][-+]?[0-9]+)?(?:,\s*-?[0-9.]+(?:[eE][-+]?[0-9]+)?)+")


def glue_values(argv: list[str], flags: Iterable[str]) -> list[str]:
    """`argv` with `FLAG -X,Y` written `FLAG=-X,Y` for each of `flags`."""
    wanted = set(flags)
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        if token in wanted and i + 1 < len(argv) and _COORDS.fullmatch(argv[i + 1]):
            out.append(f"{token}={argv[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out
