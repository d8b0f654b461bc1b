"""The report: one function per section, each appending Markdown and the targets it measures.

`main(out, seeds)` runs every section in order and writes `out/README.md` with the PNGs beside
it; the exit status is 0 when every target the report checks is met.
"""

from __future__ import annotations

import shlex
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.evaluation.flights import fly_greedy_rss, fly_shortest
from companion.reproduce.cases import PLANS, VARIANTS, all_starts, load_plan, run_case, world_for
from companion.reproduce.figures import curve_png, heatmap_png, paths_png
from companion.reproduce.tables import CASE_HEAD, case_rows, fmt, fmt_xy, md_table, paper_row
from companion.training import TrainConfig, train
from companion.training.reference import run_episodes_python
from companion.training.rng import SplitMix64

__all__ = ["main"]


@dataclass
class _Report:
    """What the sections share: where the report goes, the worlds built, the text so far."""

    out: Path
    seeds: int
    log: Callable[[str], None]
    missions: dict[str, Any]
    cache: dict[str, Any] = field(default_factory=dict)
    md: list[str] = field(default_factory=list)
    targets: list[tuple[str, bool, str]] = field(default_factory=list)


def _pic(name: str) -> str:
    return f"![{name}]({name})"


def _heat_maps(rep: _Report) -> None:
    """Our plans and their RSS maps at 2.4 and 5 GHz."""
    out, cache, md, missions, log = rep.out, rep.cache, rep.md, rep.missions, rep.log
    log("plans and heat maps")
    md += ["## Our floor plans and their RSS maps (2.4 vs 5 GHz)", "",
           "The paper's Table I fixes size, door, window and wall counts and the victim; the "
           "layouts are ours (`missions/floorplan1.yaml`, `missions/floorplan2.yaml`): the "
           "straight line to the victim is blocked and the search must go through the one "
           "door. Heat maps show the best-heading RSS of the directional receiver at 1.5 m; "
           "the red contour is the found region (RSS >= 25 dBm - FSPL(2 m)).", ""]
    heat_rows = []
    for p in PLANS:
        m = missions[p]
        m5 = m.with_changes(victim={"frequency_hz": 5e9})
        w24, w5 = world_for(m, cache), world_for(m5, cache)
        a = heatmap_png(m, w24, out / f"heat_{p}_2.4GHz.png", f"{p}, 2.4 GHz")
        b = heatmap_png(m5, w5, out / f"heat_{p}_5GHz.png", f"{p}, 5 GHz")
        md += [f"| {p}, 2.4 GHz | {p}, 5 GHz |", "|---|---|",
               f"| {_pic(a.name)} | {_pic(b.name)} |", ""]
        for f_ghz, w in (("2.4", w24), ("5", w5)):
            best = np.asarray(w.rss_map.rss_dbm).max(axis=0)[w.grid.free]
            heat_rows.append([p, f_ghz, f"{w.threshold_dbm:.2f}", f"{np.median(best):.1f}",
                              f"{np.percentile(best, 10):.1f}", str(int(w.found.sum()))])
    md += ["Paper (Figs. 12-13): \"the RSS of 2.4 GHz band is better in comparison to 5 GHz "
           "band\", and 2.4 GHz goes through walls better. Ours agrees: every wall loses more "
           "at 5 GHz (ITU-R P.2040) and free space loses 7.4 dB more, so the median RSS drops "
           "and the threshold itself moves (derived from FSPL at 2 m, not fixed at -21 dBm).", ""]
    md += md_table(["plan", "GHz", "found threshold dBm", "median RSS dBm", "10th pct dBm",
                    "found cells"], heat_rows)


def _tables_2_3(rep: _Report) -> None:
    """Tables II and III: 30000 episodes from the mission start."""
    out, cache, md, targets = rep.out, rep.cache, rep.md, rep.targets
    missions, log = rep.missions, rep.log
    log("Tables II and III")
    md += ["## Tables II and III: 30000 episodes from the mission start", ""]
    for p, key in (("floorplan1", "II"), ("floorplan2", "III")):
        m = missions[p]
        cases = [run_case(f"ours, {alg}", m, alg, cache) for alg in ("paper", "default")]
        world = cases[0].world
        rows = [paper_row(key)] + case_rows(cases)
        g = fly_greedy_rss(world, world.mission_start)
        sp = fly_shortest(world, world.mission_start)
        for label, f in (("greedy RSS ascent", g), ("shortest path", sp)):
            rows.append([label, fmt_xy(m.uav.start), fmt_xy(m.victim_xy()), "-", "-",
                         "yes" if f.success else f"no ({f.outcome})", str(f.steps),
                         f"{f.path_m(world):.2f}", f"{world.shortest_m[f.start]:.2f}",
                         fmt(f.path_m(world) / world.shortest_m[f.start] if f.success else None,
                             ".3f"), "0", f"{f.path_m(world) / m.uav.speed_mps:.1f}"])
        md += [f"### Table {key}: {p}", ""] + md_table(CASE_HEAD, rows)
        png = paths_png(world, {"paper": cases[0].flight, "default": cases[1].flight,
                                "greedy RSS": g, "shortest": sp},
                        out / f"table{key}_{p}.png", f"{p}: 30000 episodes from the start")
        ca = curve_png(cases[0], out / f"curve_{p}_paper.png")
        cb = curve_png(cases[1], out / f"curve_{p}_default.png")
        md += ["| trajectories | learning curve, paper | learning curve, default |",
               "|---|---|---|", f"| {_pic(png.name)} | {_pic(ca.name)} | {_pic(cb.name)} |", ""]
        d = cases[1]
        ok = d.success and d.penetrations == 0 and d.ratio is not None and d.ratio <= 1.10
        targets.append((f"{p}: default, 30000 episodes, mission start: found, 0 penetrations, "
                        f"path <= 1.10 x shortest", ok,
                        f"found {d.success}, {d.penetrations} penetrations, ratio "
                        f"{fmt(d.ratio, '.3f')} ({d.path_m:.2f} m / {d.shortest_m:.2f} m)"))
    md += ["Where ours differ: the paper's path of 111.34 m in 43 steps is 2.59 m per step and "
           "45.11 m in 19 steps is 2.37 m per step, but on its 1 m grid a step is 1 m or "
           "1.41 m, so its path lengths and step counts cannot both be grid paths. Our layouts "
           "are our own, so lengths differ anyway; the shortest collision-free path is the "
           "honest yardstick and is given beside each run. The paper's time is its MATLAB "
           "total; ours is the JIT training loop alone (the map comes from a cache).", ""]


def _tables_4_5(rep: _Report) -> None:
    """Tables IV and V: 1000 vs 30000 episodes, floorplan1 from (5, 5)."""
    out, cache, md, missions, log = rep.out, rep.cache, rep.md, rep.missions, rep.log
    log("Tables IV and V")
    m55 = missions["floorplan1"].with_changes(uav={"start": (5.0, 5.0)})
    md += ["## Tables IV and V: 1000 vs 30000 episodes, floorplan1 from (5, 5)", "",
           "The start moves to (5, 5) (a variant of the mission; the grid stays aligned). For "
           "1000 episodes the epsilon schedule keeps its shape (decay over 2/3 of the run), so "
           "both runs end equally greedy.", ""]
    cases = [run_case(f"ours, {alg}, {n} ep.", m55, alg, cache, episodes=n)
             for n in (1000, 30000) for alg in ("paper", "default")]
    rows = [paper_row("IV"), paper_row("V")] + case_rows(cases)
    md += md_table(CASE_HEAD, rows)
    world = cases[0].world
    png = paths_png(world, {c.label.removeprefix("ours, "): c.flight for c in cases}
                    | {"shortest": fly_shortest(world, world.mission_start)},
                    out / "tableIV_V_floorplan1_5_5.png", "floorplan1 from (5, 5)")
    md += [_pic(png.name), "",
           "Paper: the trajectory is the same after 1000 and 30000 iterations (111.34 m, 43 "
           "steps, from a start 20 m west of Table II's, yet the same length). Ours: "
           + "; ".join(f"{c.label.removeprefix('ours, ')} " + (
               f"found, {c.path_m:.1f} m" if c.success else "not found") for c in cases)
           + ".", ""]


def _table_6(rep: _Report) -> None:
    """Table VI: directional vs omnidirectional receiver."""
    out, cache, md, missions, log = rep.out, rep.cache, rep.md, rep.missions, rep.log
    log("Table VI")
    m6 = missions["floorplan1"].with_changes(
        uav={"start": (45.0, 90.0)},
        victim={"position": (5.0, 7.0), "antenna": {"pattern": "directional",
                                                   "boresight_deg": 45.0}})
    m6o = m6.with_changes(uav={"receiver": {"antenna": {"pattern": "omni"}}})
    md += ["## Table VI: directional vs omnidirectional receiver", "",
           "As the paper: the UAV starts at (45, 90) (the victim's room) and the victim is at "
           "(5, 7). The victim's directional antenna points north-east (45 degrees), into the "
           "building; the paper does not say where it pointed.", ""]
    cases = [run_case(f"ours, {alg}, {ant}", mm, alg, cache)
             for ant, mm in (("directional", m6), ("omni", m6o)) for alg in ("paper", "default")]
    rows = [paper_row("VI-directional"), paper_row("VI-omni")] + case_rows(cases)
    md += md_table(CASE_HEAD, rows)
    wd = cases[0].world
    png = paths_png(wd, {c.label.removeprefix("ours, "): c.flight for c in cases}
                    | {"shortest": fly_shortest(wd, wd.mission_start)},
                    out / "tableVI_floorplan1.png", "floorplan1: (45, 90) to (5, 7)")
    ha = heatmap_png(m6, wd, out / "tableVI_heat_directional.png", "Table VI world, directional RX")
    hb = heatmap_png(m6o, cases[2].world, out / "tableVI_heat_omni.png", "Table VI world, omni RX")
    md += ["| trajectories | directional RX | omni RX |", "|---|---|---|",
           f"| {_pic(png.name)} | {_pic(ha.name)} | {_pic(hb.name)} |", "",
           "Paper: directional 16.56 s vs omni 17.10 s, the same 50.43 m path in 20 steps; it "
           "concludes that the directional antenna converges faster. The straight line from "
           "(45, 90) to (5, 7) is already 92.1 m, so a 50.43 m path between them is impossible "
           "in any layout. In ours the antenna changes the reward the paper's algorithm sees "
           "(the directional reading jumps with the heading) and what it finds; with `default` "
           "both antennas give a shortest path, since its RSS term cannot change which path is "
           "best. The 0.5 s time difference in the paper is within what timing noise gives.",
           ""]


def _frequencies(rep: _Report) -> None:
    """The same search at 2.4 and 5 GHz."""
    cache, md, missions, log = rep.cache, rep.md, rep.missions, rep.log
    log("2.4 vs 5 GHz")
    md += ["## 2.4 vs 5 GHz: the same search at both frequencies", ""]
    cases = []
    for p in PLANS:
        for f_hz in (2.4e9, 5e9):
            mm = missions[p] if f_hz == 2.4e9 else missions[p].with_changes(
                victim={"frequency_hz": f_hz})
            for alg in ("paper", "default"):
                cases.append(run_case(f"{p}, {f_hz / 1e9:g} GHz, {alg}", mm, alg, cache))
    md += md_table(CASE_HEAD, case_rows(cases))


def _random_starts(rep: _Report) -> None:
    """Trained from random starts, flown from every free cell (one of the report's targets)."""
    cache, md, targets, missions, log = rep.cache, rep.md, rep.targets, rep.missions, rep.log
    log("targets: random starts")
    md += ["## Trained from random starts, flown from every free cell", "",
           "`training.starts: random`: each episode starts in a random free cell from which "
           "the victim can be reached; the greedy policy is then flown from every such cell "
           "(30000 episodes, seed 0). `to optimum` divides by the shortest path that ends "
           "with a found reading at the heading flown (the flight's found test): with a "
           "directional receiver the one found cell counts only when entered from some "
           "directions, so the reference of docs/DESIGN.md section 9 (any direction) is a "
           "little short.", ""]
    rows = []
    for p in PLANS:
        m = missions[p]
        world = world_for(m, cache)
        for alg in ("paper", "default"):
            r = train(TrainConfig.from_mission(m, algorithm=alg, starts="random"), m,
                      world=world)
            s = all_starts(world, r.policy)
            rows.append([p, alg, str(s.n_starts), f"{s.success_rate:.2%}",
                         fmt(s.mean_ratio, ".4f"), fmt(s.mean_ratio_to_optimum, ".4f"),
                         f"{s.spl:.4f}", str(s.wall_penetrations), f"{r.wall_s:.3f}"])
            if alg == "default":
                ok = (s.success_rate >= 0.99 and s.mean_ratio is not None
                      and s.mean_ratio <= 1.15 and s.wall_penetrations == 0)
                targets.append((f"{p}: default, random starts: success >= 99 % of free cells, "
                                "mean ratio <= 1.15", ok,
                                f"success {s.success_rate:.2%} of {s.n_starts} cells, mean "
                                f"ratio {fmt(s.mean_ratio, '.4f')} (to optimum "
                                f"{fmt(s.mean_ratio_to_optimum, '.4f')}), SPL {s.spl:.4f}, "
                                f"{s.wall_penetrations} penetrations"))
    md += md_table(["plan", "algorithm", "starts", "success", "mean ratio", "to optimum", "SPL",
                    "pen.", "train s"], rows)


def _ablation(rep: _Report) -> None:
    """What each choice of `default` gains."""
    cache, md, missions, log, seeds = rep.cache, rep.md, rep.missions, rep.log, rep.seeds
    log(f"ablation ({len(VARIANTS)} variants x {len(PLANS)} plans x {seeds} seeds)")
    md += ["## What each choice of `default` gains (ablation)", "",
           f"Each row changes one thing; {seeds} training seeds (0..{seeds - 1}), 30000 "
           "episodes each. *Mission start*: training from the mission start, greedy flight "
           "from it: how many seeds found the victim and their mean ratio. *Random starts*: "
           "training from random starts, flight from every free cell: success rate and mean "
           "ratio, averaged over the seeds.", ""]
    rows = []
    res: dict[tuple[str, str], tuple[int, float | None, float, float | None]] = {}
    for alg, label, over in VARIANTS:
        cells = [label]
        for p in PLANS:
            m = missions[p]
            world = world_for(m, cache)
            found, ratios, succ, mr = 0, [], [], []
            for seed in range(seeds):
                c = run_case(label, m, alg, cache, seed=seed, **over)
                found += int(c.success)
                if c.ratio is not None:
                    ratios.append(c.ratio)
                r = train(TrainConfig.from_mission(m, algorithm=alg, starts="random", seed=seed,
                                                   **over), m, world=world)
                s = all_starts(world, r.policy)
                succ.append(s.success_rate)
                if s.mean_ratio is not None:
                    mr.append(s.mean_ratio)
            res[(label, p)] = (found, statistics.fmean(ratios) if ratios else None,
                               statistics.fmean(succ), statistics.fmean(mr) if mr else None)
            cells += [f"{found}/{seeds}", fmt(res[(label, p)][1], ".3f"),
                      f"{res[(label, p)][2]:.1%}", fmt(res[(label, p)][3], ".3f")]
        rows.append(cells)
        log(f"  {' | '.join(cells)}")
    head = ["variant"]
    for p in PLANS:
        head += [f"{p} start: found", "ratio", "random: success", "mean ratio"]
    md += md_table(head, rows)

    def fp1(label: str) -> str:
        f, ratio, sr, mr = res[(label, "floorplan1")]
        return (f"floorplan1: start {f}/{seeds} found (ratio {fmt(ratio, '.3f')}), random "
                f"starts {sr:.1%} (ratio {fmt(mr, '.3f')})")

    md += ["Why each choice (the figures quoted are floorplan1's, from the table):", "",
           "- **RSS at the best heading** (`reading: best_heading`). With a directional "
           "receiver the reading after a move depends on the heading flown (30 dB front to "
           "back), so RSS_t - RSS_{t-1} depends on the previous move as well as on the cell: "
           "the reward is not Markov in the cell state, and the Q-values of a cell average "
           "returns of different arrivals. Using the cell's best-heading RSS (its \"RSS "
           "label\" in the paper's words, what the heat map shows) makes the term a "
           "function of the state. The found test stays the reading at the heading flown, as "
           f"in flight. Without it: {fp1('- RSS at the best heading (flown heading)')}.",
           "- **gamma = 1.** With a state potential, the sum of RSS differences telescopes to "
           "RSS_end - RSS_start whatever the path, so the RSS term shapes learning without "
           "changing which path is best (potential-based shaping, Ng, Harada and Russell "
           "1999). With gamma < 1 and dBm below 0 each step instead pays (1 - gamma)|RSS|, "
           "least where the RSS is high, which bends paths toward strong-signal areas. "
           f"With the mission's 0.95: {fp1('- gamma = 1 (mission value 0.95)')}.",
           "- **Step cost.** With gamma = 1 and the RSS term neutral, a path that goes round "
           "in circles is worth as much as the straight one; a cost per metre makes the "
           f"shortest path the optimum. Without it: {fp1('- step cost')}.",
           "- **Found bonus.** Makes reaching the victim worth more than anything else and "
           f"sets the scale of optimism (Q starts at 0). Without it: {fp1('- found bonus')}.",
           "- **alpha = 1.** The training world is deterministic (a fixed map, a fixed move "
           "table, a Markov reward), so one sample of r + max Q' is its expectation; "
           "averaging with alpha = 0.1 only slows the backup of values along 100-step paths. "
           f"With the mission's 0.1: {fp1('- alpha = 1 (mission value 0.1)')}.",
           "- **Wall penalty learned on the attempted move.** In the paper's rule the blocked "
           "action is replaced and never updated, so it keeps its initial 0; once the real "
           "values are negative the greedy policy asks for the wall and then flies a random "
           f"replacement. Without it: {fp1('- wall penalty (paper rule for blocked moves)')}.",
           "- **Bootstrap at the step limit.** A time limit is not a property of the state; "
           "treating it as terminal undervalues cells for the wrong reason (Pardo et al. "
           f"2018). Without it: {fp1('- bootstrap at the step limit')}.",
           "- Not kept: optimistic initial values (unvisited actions keep looking better than "
           f"the known way: {fp1('+ optimistic initial values (q_init = 300)')}) and a faster "
           f"epsilon decay (no clear change: "
           f"{fp1('+ faster epsilon decay (over 10000 episodes)')}); the mission's schedule "
           "stays. Exploring starts are the `random` starts mode itself. Eligibility traces "
           "were not tried: the targets were met without them.", ""]


def _speed(rep: _Report) -> None:
    """Training speed: the JIT loop against the textbook loop (one of the report's targets)."""
    cache, md, targets, missions, log = rep.cache, rep.md, rep.targets, rep.missions, rep.log
    log("speed")
    m = missions["floorplan1"]
    world = world_for(m, cache)
    cfg = TrainConfig.from_mission(m, algorithm="paper")
    jit = [train(cfg, m, world=world, chunk_episodes=cfg.episodes) for _ in range(3)]
    jit_wall = statistics.median(r.wall_s for r in jit)
    q = np.zeros((world.n_states, 8))
    n_py = 300
    t0 = time.perf_counter()
    *_, py_updates = run_episodes_python(
        q, world.next_state, world.rss, world.rss, world.start_rss, world.threshold_dbm,
        world.step_len_m, np.array([world.mission_start]), False, n_py, cfg.max_steps,
        cfg.alpha, cfg.gamma, cfg.epsilon_start, cfg.epsilon_end, cfg.epsilon_decay_episodes,
        0.0, 0.0, 0.0, False, False, SplitMix64(cfg.seed))
    py_rate = py_updates / (time.perf_counter() - t0)
    jit_rate = jit[0].updates / jit_wall
    speed_ok = jit_rate >= 10e6 and jit_wall < 5.0
    targets.append(("speed: >= 10 M Q-updates/s on one core, 30000 episodes < 5 s", speed_ok,
                    f"{jit_rate / 1e6:.1f} M updates/s, 30000 episodes (paper algorithm, "
                    f"floorplan1) in {jit_wall:.3f} s"))
    md += ["## Training speed", "",
           "| | episodes | Q-updates | wall s | M updates/s |", "|---|---|---|---|---|",
           "| paper's MATLAB (Table II) | 30000 | ? | 74.7 | ? |",
           f"| ours, numba JIT (median of 3) | 30000 | {jit[0].updates} | {jit_wall:.3f} | "
           f"{jit_rate / 1e6:.1f} |",
           f"| ours, textbook Python loop | {n_py} | {py_updates} | "
           f"{py_updates / py_rate:.2f} | {py_rate / 1e6:.3f} |", "",
           f"The JIT loop is {jit_rate / py_rate:.0f} x the textbook loop per Q-update and "
           "gives the same Q-table bit for bit (a test checks it). The full benchmark, with "
           "medians of several runs and the compile time reported apart: "
           "`.venv/bin/python bench/bench_train.py`.", ""]


_SECTIONS = (_heat_maps, _tables_2_3, _tables_4_5, _table_6, _frequencies, _random_starts,
             _ablation, _speed)


def command_line(out: Path, seeds: int) -> str:
    """The `companion reproduce` command that writes this report to `out` with `seeds`."""
    return shlex.join(["companion", "reproduce", "--out", str(out), "--seeds", str(seeds)])


def main(out: Path, seeds: int = 3, log: Callable[[str], None] = print,
         command: str | None = None) -> int:
    """Write the report to `out`; `seeds` training seeds per ablation variant. `command` is
    the command line the report says generated it (default: `command_line(out, seeds)`)."""
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    rep = _Report(out=out, seeds=seeds, log=log, missions={p: load_plan(p) for p in PLANS})
    command = command or command_line(out, seeds)
    rep.md += ["# Reproducing Kulkarni et al. 2020 on our floor plans", "",
             f"Generated by `{command}` (the same as `python bench/reproduce.py` with those "
             "flags). Every run is seeded (training seed 0 unless said); "
             "times are wall-clock seconds on the machine that generated this file. "
             "`paper` is the paper's Algorithm 1 verbatim, `default` is ours (tabular "
             "Q-learning, RSS-difference reward plus what the ablation below shows it needs). "
             "`ratio` is path length / the shortest collision-free path to the nearest found "
             "cell (docs/DESIGN.md section 9); `pen.` wall penetrations (flown segments the "
             "geometry's wall rule does not clear); `flight s` the path at the mission's "
             "1 m/s.", "",
             "The paper's figures are not part of its reference text here (the `.tex` has "
             "empty `includegraphics`), so the paper's side of every comparison is its tables' "
             "numbers and its captions.", ""]
    intro_end = len(rep.md)
    from sar_common.progress import progress

    with progress(total=len(_SECTIONS), desc="reproduce", unit="section") as bar:
        for section in _SECTIONS:
            section(rep)
            bar.update(1)
    md = rep.md
    head_md = ["## Targets: the shortest paths of `default` and the training speed", ""]
    head_md += md_table(["target", "met", "measured"],
                        [[t, "yes" if ok else "**no**", txt] for t, ok, txt in rep.targets])
    md = md[:intro_end] + head_md + md[intro_end:]
    md += [f"_Report generated in {time.perf_counter() - t_start:.0f} s._", ""]
    (out / "README.md").write_text("\n".join(md), encoding="utf-8")
    log(f"wrote {out / 'README.md'}")
    return 0 if all(ok for _, ok, _ in rep.targets) else 1
