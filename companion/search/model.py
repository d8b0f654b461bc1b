"""The plan model: what rf_world's radio model predicts for every victim cell, from every cell.

A rescue team has the building's drawings and knows the phone's band and power, not where it
lies. The plan model is the prediction a searcher compares its readings with: for every
candidate victim cell v (the free cells reachable from the start) and every drone cell d and
receiver heading h, the mean RSS `pred[d, h, v]` of rf_world's fast engine at order 1
(walls, antennas, one bounce), calibrated on a few victims against the mission's own
reflection order:

- a diffuse floor (`diffuse_floor`): a directional receiver facing away from the phone hears
  the power scattered in from every side, which one bounce leaves out. Order 1 puts such a
  reading up to the front-to-back ratio (30 dB) below the best heading; the higher orders and
  Sionna RT put it far less (measured: the error grows with that gap, to +4 dB against our
  order 2 and +8 dB against Sionna RT). The floor adds `10^(diffuse_db / 10)` times the
  best heading's power (mW) at each (cell, victim), with `diffuse_db` the value of
  `DIFFUSE_GRID_DB` that fits the mission's order best (least RMSE after the bias), or none
  where no value beats none;
- then `bias_db`, the median difference left.

Shadowing, fading and noise are not in it: the belief treats them as model error
(`companion.search.belief`).

Readings are stored as uint8 in `STEP_DB` steps above `floor_dbm` (the receiver's sensitivity
minus a margin; "no signal" is 0), so a 2,700-cell plan takes 60 MB. It also keeps the
8-connected shortest path length between every candidate and every cell (`dist_m`), which the
searchers use to steer and the training uses to draw victims. Built once per plan and cached
under `<cache>/plan-models/` (the map cache: `$SAR_CACHE_DIR` or ~/.cache/uav-rf-sar/maps),
keyed by the plan's geometry and radio settings, never by the victim.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cached_property
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.search.paths import all_path_lengths
from companion.search.plan import KnownPlan
from rf_world.compiled import CompiledMission, compile_mission
from rf_world.maps import default_cache_dir
from rf_world.mission import Mission

__all__ = ["DIFFUSE_GRID_DB", "MODEL_VERSION", "STEP_DB", "PlanModel", "diffuse_floor",
           "plan_model_for", "plan_model_key"]

MODEL_VERSION = 2
STEP_DB = 0.5
_CALIBRATION_VICTIMS = 6
DIFFUSE_GRID_DB: tuple[float, ...] = tuple(-35.0 + 2.5 * k for k in range(9))
"""The diffuse floors tried (dB below the best heading's power): -35 to -15."""


@dataclass(frozen=True, eq=False)
class PlanModel:
    """Predicted mean RSS for every (drone cell, heading, candidate victim) of one plan."""

    pred_u8: NDArray[np.uint8]        # [S, H, V]
    floor_dbm: float                  # value of code 0 ("no signal")
    bias_db: float
    cand: NDArray[np.int64]           # [V] candidate victim cells
    dist_m: NDArray[np.float32]       # [V, S] path length candidate -> cell (inf: unreachable)
    meta: dict[str, Any]

    @property
    def n_headings(self) -> int:
        return int(self.pred_u8.shape[1])

    @property
    def n_cand(self) -> int:
        return int(self.cand.shape[0])

    def pred_dbm(self, cell: int, heading: int) -> NDArray[np.float64]:
        """[V] predicted mean RSS (dBm, bias included) at `cell` facing `heading` (action)."""
        code = self.pred_u8[cell, heading % self.n_headings].astype(np.float64)
        return self.floor_dbm + code * STEP_DB + self.bias_db

    @cached_property
    def cand_index(self) -> NDArray[np.int64]:
        """[S] index of each cell among the candidates, -1 where it is none."""
        out = np.full(self.pred_u8.shape[0], -1, dtype=np.int64)
        out[self.cand] = np.arange(self.n_cand)
        return out


def plan_model_key(mission: Mission) -> str:
    """What the model depends on: plan, grid, start, heights, transmitter, receiver, band."""
    d = mission.model_dump(mode="json")
    phone = d["victim"] if "victim" in d else d["victims"][0]  # the model's phone: the first
    keep = {"floorplan": d["floorplan"], "grid": d["grid"], "uav": d["uav"],
            "victim": {k: v for k, v in phone.items() if k != "position"},
            "reflections": d["radio"]["reflections"], "combine": d["radio"]["combine"],
            "version": MODEL_VERSION}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:20]


def _predict(args: tuple[CompiledMission, NDArray[np.float64], NDArray[np.float64], int,
                         float]) -> NDArray[np.uint8]:
    """Worker: uint8 codes [len(victims), S, H] for the mission's phone at `victims_xy`, the
    walls and antennas of the compiled mission, reflections of order `reflections`."""
    world, victims_xy, points, reflections, floor = args
    headings = _headings(world.rx_antenna.directional)
    out = np.empty((len(victims_xy), points.shape[0], len(headings)), dtype=np.uint8)
    for i, xy in enumerate(victims_xy):
        rss = world.phone_mean_rss_dbm((xy[0], xy[1]), points, headings[None, :],
                                       reflections=reflections)
        out[i] = _encode(rss, floor)
    return out


def diffuse_floor(codes: NDArray[np.uint8], floor_dbm: float,
                  diffuse_db: float | None) -> NDArray[np.uint8]:
    """`codes` [S, H, ...] with the diffuse floor: at every cell (axis 0) and victim (the axes
    after the headings), each heading's power P_h (mW) becomes P_h + 10^(diffuse_db / 10) x
    max_h P_h, coded again. Code 0 (below the floor) counts as no power. None: unchanged."""
    if diffuse_db is None:
        return codes
    frac = 10.0 ** (diffuse_db / 10.0)
    out = np.empty_like(codes)
    for s0 in range(0, codes.shape[0], 128):
        c = codes[s0:s0 + 128].astype(np.float32)
        mw = np.where(c > 0, 10.0 ** ((floor_dbm + c * STEP_DB) / 10.0), 0.0)
        mw = mw + frac * mw.max(axis=1, keepdims=True)
        with np.errstate(divide="ignore"):
            dbm = 10.0 * np.log10(mw)
        out[s0:s0 + 128] = _encode(np.where(mw > 0, dbm, np.nan), floor_dbm)
    return out


def _calibrate(full: NDArray[np.uint8], order1: NDArray[np.uint8], floor_dbm: float,
               directional: bool) -> tuple[float | None, float, dict[str, float]]:
    """The diffuse floor and the bias that fit `full` (the mission's order, [n, S, H]) from
    `order1` (the same victims at order 1, [S, H, n]): (diffuse_db, bias_db, RMSE by
    choice). The cells compared are those both put above the floor."""
    both = (full > 0) & (order1.transpose(2, 0, 1) > 0)
    fits: dict[str, float] = {}
    if not both.any():
        return None, 0.0, fits
    tries: list[float | None] = [None, *DIFFUSE_GRID_DB] if directional else [None]
    best: tuple[float, float | None, float] = (np.inf, None, 0.0)
    for d in tries:
        model = diffuse_floor(order1, floor_dbm, d).transpose(2, 0, 1)
        diff = (full.astype(np.float64) - model)[both] * STEP_DB
        bias = float(np.median(diff))
        rmse = float(np.sqrt(np.mean((diff - bias) ** 2)))
        fits["none" if d is None else f"{d:g}"] = round(rmse, 3)
        if rmse < best[0] - 1e-9:
            best = (rmse, d, bias)
    return best[1], best[2], fits


def _encode(rss: NDArray[np.float64], floor: float) -> NDArray[np.uint8]:
    code = np.rint((np.nan_to_num(rss, nan=floor) - floor) / STEP_DB)
    return np.clip(code, 0, 255).astype(np.uint8)


def _headings(directional: bool) -> NDArray[np.float64]:
    return np.arange(8, dtype=np.float64) * 45.0 if directional else np.zeros(1)


def _build(plan: KnownPlan, key: str, *, workers: int, progress: bool) -> PlanModel:
    world = plan.world
    mission = world.mission
    reach = plan.reachable_from(plan.start_cell) & plan.free
    cand = np.flatnonzero(reach)
    floor = mission.uav.receiver.sensitivity_dbm - 10.0
    points = np.column_stack([plan.xy, np.full(plan.n_cells, mission.uav.altitude_m)])
    order = mission.radio.reflections
    chunks = np.array_split(cand, max(1, min(len(cand), workers * 8)))
    pred = np.empty((plan.n_cells, len(_headings(world.rx_antenna.directional)), len(cand)),
                    dtype=np.uint8)
    jobs = [(world, plan.xy[c], points, 1, floor) for c in chunks]
    bar = None
    if progress:
        from sar_common.progress import progress as progress_bar
        bar = progress_bar(total=len(cand), desc=f"plan model {mission.name}", unit="victim",
                           leave=False)
    at = 0
    with contextlib.ExitStack() as stack:
        mapper: Any = map
        if workers > 1:
            pool = stack.enter_context(
                ProcessPoolExecutor(workers, mp_context=get_context("fork")))
            mapper = pool.map
        for c, res in zip(chunks, mapper(_predict, jobs), strict=True):
            pred[:, :, at:at + len(c)] = res.transpose(1, 2, 0)
            at += len(c)
            if bar is not None:
                bar.update(len(c))
    if bar is not None:
        bar.close()
    bias = 0.0
    diffuse: float | None = None
    fits: dict[str, float] = {}
    if order != 1:
        rng = np.random.default_rng(0)
        pick = rng.choice(len(cand), size=min(_CALIBRATION_VICTIMS, len(cand)), replace=False)
        full = _predict((world, plan.xy[cand[pick]], points, order, floor))
        diffuse, bias, fits = _calibrate(full, pred[:, :, pick], floor, pred.shape[1] > 1)
        pred = diffuse_floor(pred, floor, diffuse)
    dist = all_path_lengths(plan.next_state, plan.step_m, cand)
    meta = {"version": MODEL_VERSION, "mission": mission.name, "key": key,
            "reflections_model": 1, "reflections_mission": order, "bias_db": bias,
            "diffuse_db": diffuse, "calibration_rmse_db": fits,
            "floor_dbm": floor, "step_db": STEP_DB, "n_cand": int(len(cand))}
    return PlanModel(pred_u8=pred, floor_dbm=floor, bias_db=bias, cand=cand,
                     dist_m=dist, meta=meta)


def _cache_file(name: str, key: str, cache_dir: str | os.PathLike[str] | None) -> Path:
    base = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return base / "plan-models" / f"{name}-{key}.npz"


def plan_model_for(mission: Mission | CompiledMission, *,
                   cache_dir: str | os.PathLike[str] | None = None,
                   plan: KnownPlan | None = None, workers: int | None = None,
                   progress: bool = False) -> PlanModel:
    """The mission's plan model, from the cache when there, else built and cached. `plan`,
    when given, must be the mission's (it holds the compiled mission the model is built on)."""
    if plan is None:
        world = mission if isinstance(mission, CompiledMission) else compile_mission(mission)
        plan = KnownPlan.of(world)
    key = plan_model_key(plan.world.mission)
    path = _cache_file(plan.world.mission.name, key, cache_dir)
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("key") == key:
                    return PlanModel(pred_u8=z["pred_u8"], floor_dbm=float(meta["floor_dbm"]),
                                     bias_db=float(meta["bias_db"]), cand=z["cand"],
                                     dist_m=z["dist_m"], meta=meta)
        except (OSError, ValueError, KeyError):
            pass
    workers = workers or min(2, os.cpu_count() or 1)
    model = _build(plan, key, workers=workers, progress=progress)
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}.npz")
        np.savez(tmp, pred_u8=model.pred_u8, cand=model.cand, dist_m=model.dist_m,
                 meta=np.array(json.dumps(model.meta)))
        tmp.replace(path)
    return model
