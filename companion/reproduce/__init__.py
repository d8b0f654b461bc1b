"""`companion reproduce [--out DIR]`: rerun the paper's comparisons into a Markdown report.

Kulkarni et al. 2020, Tables II-VI and the 2.4 vs 5 GHz heat maps, on our floor plans, with the
paper's algorithm (`paper`) and ours (`default`) side by side, the shortest path as the
reference, the targets it must reach measured, an ablation of every choice in `default`, and the
training speed. Also runnable as `python bench/reproduce.py`. Everything is seeded: the same
code gives the same report (timings aside).
"""

from companion.reproduce.cases import PAPER, PLANS, VARIANTS, Case, run_case
from companion.reproduce.cli import configure, run
from companion.reproduce.report import main

__all__ = ["PAPER", "PLANS", "VARIANTS", "Case", "configure", "main", "run", "run_case"]
