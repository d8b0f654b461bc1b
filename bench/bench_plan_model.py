"""How far the belief's plan model is from the world it searches, by heading gap.

    python bench/bench_plan_model.py [--plans missions/floorplan1.yaml,...] [--victims 20]
        [--engines fast,sionna] [--seed 0] [--out out/plan_model]

For the victims `bench_search.py --part a` draws (`--seed`), the world's mean map (the
mission's own reflection order in our fast engine, or Sionna RT's map with the `sionna` extra;
the mission's antennas, all 8 headings of a directional receiver) is compared with three
models of it at every free cell and heading:

- `order 1`: the fast engine at order 1 with the plan model's calibration bias left out;
- `plan model`: what the belief uses (`companion.search.model`: order 1, the diffuse floor,
  the bias);
- `no floor`: order 1 with the median bias over these cells (a constant bias only);
- `ours N`, in Sionna's world only: our fast engine itself at reflection order N (`--orders`,
  default the mission's), so that column is the two engines' disagreement with the mission's
  antennas (bench_fidelity's is with isotropic ones).

Rows are binned by the heading gap of order 1: how far the heading's prediction lies under the
best heading's at that cell (0 dB: facing the phone's strongest path; 20-30 dB: the phone in
the receiver's back lobe). Each cell shows the mean error (world - model) and its standard
deviation, in dB, over the cells both put above the model's floor. Writes
OUT/bench_plan_model.json and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.evaluation.truth import TruthWorld, WorldDraw  # noqa: E402
from companion.evaluation.victims import draw_victims  # noqa: E402
from companion.search.model import STEP_DB, _predict, plan_model_for  # noqa: E402
from companion.search.plan import KnownPlan  # noqa: E402
from rf_world.engines import check_engine, engine_settings  # noqa: E402
from rf_world.mission import Mission, load_mission  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
GAP_BINS_DB = (0.0, 3.0, 6.0, 10.0, 15.0, 20.0, 30.0, 100.0)
MODELS = ("order 1", "no floor", "plan model")


def _stats(err: list[NDArray[np.float64]]) -> dict[str, float]:
    e = np.concatenate(err) if err else np.zeros(0)
    if e.size == 0:
        return {"n": 0}
    return {"n": int(e.size), "mean_db": float(e.mean()), "sd_db": float(e.std()),
            "rmse_db": float(np.sqrt(np.mean(e ** 2)))}


def bench_plan(mission: Mission, args: argparse.Namespace) -> dict[str, Any]:
    """The tables of one plan (`args`: victims, seed, engines, orders)."""
    plan = KnownPlan.of(mission)
    model = plan_model_for(mission, plan=plan)
    victims = draw_victims(plan, args.victims, np.random.default_rng(args.seed))
    points = np.column_stack([plan.xy, np.full(plan.n_cells, mission.uav.altitude_m)])
    cand = model.cand_index[[plan.cell_of(*v) for v in victims]]
    order1 = _predict((plan.world, np.array(victims), points, 1, model.floor_dbm))  # [n, S, H]
    orders = [mission.radio.reflections if o == "mission" else int(o) for o in args.orders]
    ours_cols = [f"ours {o}" for o in dict.fromkeys(orders)]
    out: dict[str, Any] = {"plan": mission.name, "diffuse_db": model.meta.get("diffuse_db"),
                           "bias_db": model.bias_db, "engines": {}}
    for engine in args.engines:
        settings = engine_settings(argparse.Namespace(
            engine=engine, sionna_rays=None, sionna_depth=None, sionna_diffraction=False))
        cols = [*MODELS, *(ours_cols if engine != "fast" else [])]
        err: dict[str, list[list[NDArray[np.float64]]]] = {
            k: [[] for _ in GAP_BINS_DB[:-1]] for k in cols}
        raw: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]] = []
        for k, xy in enumerate(victims):
            world = TruthWorld(mission=mission, victim_xy=xy, world_seed=0, draw=WorldDraw(),
                               plan=plan, engine=engine, engine_settings=settings)
            truth = world.mean_dbm.T  # [S, H]
            ours = {c: TruthWorld(mission=mission.with_changes(radio={"reflections": int(c[5:])}),
                                  victim_xy=xy, world_seed=0, draw=WorldDraw(),
                                  plan=plan).mean_dbm.T
                    for c in (ours_cols if engine != "fast" else [])}
            o1 = model.floor_dbm + order1[k].astype(np.float64) * STEP_DB
            pm = model.floor_dbm + model.pred_u8[:, :, cand[k]].astype(np.float64) * STEP_DB
            ok = ((order1[k] > 0) & (model.pred_u8[:, :, cand[k]] > 0) & np.isfinite(truth)
                  & plan.free[:, None])
            gap = o1.max(axis=1, keepdims=True) - o1
            raw.append((truth - o1, gap, ok))
            for b in range(len(GAP_BINS_DB) - 1):
                sel = ok & (gap >= GAP_BINS_DB[b]) & (gap < GAP_BINS_DB[b + 1])
                err["order 1"][b].append((truth - o1)[sel])
                err["plan model"][b].append((truth - pm - model.bias_db)[sel])
                for c, o in ours.items():
                    err[c][b].append((truth - o)[sel & np.isfinite(o)])
        # a constant bias only: the median error of order 1 over every compared cell
        bias = float(np.median(np.concatenate([r[0][r[2]] for r in raw])))
        for r, gap, ok in raw:
            for b in range(len(GAP_BINS_DB) - 1):
                sel = ok & (gap >= GAP_BINS_DB[b]) & (gap < GAP_BINS_DB[b + 1])
                err["no floor"][b].append(r[sel] - bias)
        out["engines"][engine] = {
            "constant_bias_db": bias,
            "bins": [{"gap_db": [GAP_BINS_DB[b], GAP_BINS_DB[b + 1]],
                      **{k: _stats(err[k][b]) for k in cols}}
                     for b in range(len(GAP_BINS_DB) - 1)],
            "all": {k: _stats([x for row in err[k] for x in row]) for k in cols}}
    return out


def _table(r: dict[str, Any], engine: str) -> str:
    e = r["engines"][engine]
    cols = [k for k in e["all"]]
    lines = [f"{r['plan']}, world: {engine} (plan model floor {r['diffuse_db']} dB, bias "
             f"{r['bias_db']:+.1f} dB; constant bias {e['constant_bias_db']:+.1f} dB)",
             "| heading gap dB | cells | " + " | ".join(f"{k}: mean / sd" for k in cols)
             + " |", "|---" * (2 + len(cols)) + "|"]
    for row in [*e["bins"], {"gap_db": ["all", ""], **e["all"]}]:
        lo, hi = row["gap_db"]
        cells = " | ".join(f"{row[k]['mean_db']:+.2f} / {row[k]['sd_db']:.2f}"
                           if row[k]["n"] else "-" for k in cols)
        label = "all" if lo == "all" else f"{lo:g}-{hi:g}"
        lines.append(f"| {label} | {row['order 1']['n']} | {cells} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", default="missions/floorplan1.yaml,missions/floorplan2.yaml")
    parser.add_argument("--victims", type=int, default=20)
    parser.add_argument("--engines", default="fast,sionna")
    parser.add_argument("--seed", type=int, default=0, help="seed of the victims")
    parser.add_argument("--orders", nargs="+", default=["mission"],
                        help="our orders compared with Sionna's world ('mission': the plan's)")
    parser.add_argument("--out", type=Path, default=Path("out/plan_model"))
    args = parser.parse_args()
    args.engines = [e for e in args.engines.split(",") if e]
    for e in args.engines:
        check_engine(e)
    results = []
    for p in args.plans.split(","):
        path = Path(p) if Path(p).is_absolute() else REPO / p
        r = bench_plan(load_mission(path), args)
        results.append(r)
        for e in args.engines:
            print(_table(r, e) + "\n", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_plan_model.json").write_text(json.dumps(
        {"command": " ".join(sys.argv), "victims": args.victims, "seed": args.seed,
         "plans": results}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
