"""Markdown tables of the report: number formats, the runs' rows and the paper's rows."""

from __future__ import annotations

import math
from collections.abc import Iterable

from companion.reproduce.cases import PAPER, Case

__all__ = ["CASE_HEAD", "case_rows", "fmt", "fmt_xy", "md_table", "paper_row"]


def fmt(v: float | None, spec: str = ".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def fmt_xy(p: Iterable[float]) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in p) + ")"


def md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


def case_rows(cases: list[Case]) -> list[list[str]]:
    rows = []
    for c in cases:
        rows.append([c.label, fmt_xy(c.mission.uav.start), fmt_xy(c.mission.victim_xy()),
                     str(c.episodes), f"{c.train_wall_s:.3f}",
                     "yes" if c.success else f"no ({c.flight.outcome})", str(c.steps),
                     f"{c.path_m:.2f}",
                     f"{c.shortest_m:.2f}", fmt(c.ratio, ".3f"), str(c.penetrations),
                     f"{c.flight_time_s:.1f}"])
    return rows


CASE_HEAD = ["run", "start", "target", "episodes", "train s", "found", "steps", "path m",
             "shortest m", "ratio", "pen.", "flight s"]


def paper_row(key: str) -> list[str]:
    p = PAPER[key]
    name, _, variant = key.partition("-")
    label = f"**paper, Table {name}{', ' + variant if variant else ''}**"
    return [label, fmt_xy(p["start"]), fmt_xy(p["target"]),
            str(p["episodes"]), f"{p['time_s']:g} (total)", "yes", str(p["steps"]),
            f"{p['path_m']:g}", "-", "-", "-", "-"]
