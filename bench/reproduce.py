"""Rerun the paper's comparisons into docs/reproduce/ (the same as `companion reproduce`).

    .venv/bin/python bench/reproduce.py [--out docs/reproduce] [--seeds 3]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.reproduce import configure, run  # noqa: E402

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    configure(parser)
    raise SystemExit(run(parser.parse_args()))
