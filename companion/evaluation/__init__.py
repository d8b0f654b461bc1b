"""Measuring a search in the simulated world (docs/DESIGN.md section 9): policies and baselines."""

from companion.evaluation.metrics import StartFigures, Summary, spl, summarise
from companion.evaluation.starts import METHODS, Evaluation, evaluate, start_states

__all__ = ["METHODS", "Evaluation", "StartFigures", "Summary", "evaluate", "spl",
           "start_states", "summarise"]
