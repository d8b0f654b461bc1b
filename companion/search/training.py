"""Training a Q-policy over random victims, on one plan or a corpus of plans, and its file.

`train_random_victims(missions, ...)` runs `kernel.run_unknown_episodes` in chunks, round-robin
over the plans (the state is the same on every plan, so one table serves them all), with a
progress bar. The policy file is docs/DESIGN.md section 8's `.npz` (`q` float32 [n_states, 8] and
`meta` JSON) with `"victims": "random"`: it is refused only for another grid spacing, band or
receiver antenna, never for another victim or building.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.search.belief import BeliefParams
from companion.search.features import ENCODERS, N_STATES
from companion.search.kernel import run_unknown_episodes
from companion.search.levels import MIN_VICTIM_PATH_M, found_threshold
from companion.search.model import STEP_DB, plan_model_for
from companion.search.plan import KnownPlan
from companion.search.searchers import BeliefCore
from companion.training.rng import seed_state
from rf_world.mission import Mission

__all__ = ["FORMAT", "RandomVictimsConfig", "TrainedPolicy", "load_random_policy",
           "policy_is_random_victims", "save_random_policy", "train_random_victims"]

FORMAT = "uav-rf-sar-policy"
VERSION = 2


@dataclass(frozen=True)
class RandomVictimsConfig:
    """Hyper-parameters of training over random victims (defaults: the measured preset)."""

    episodes: int = 6000
    seed: int = 0
    encoder: str = "descent"
    alpha: float = 0.1
    gamma: float = 0.9
    eps_start: float = 1.0
    eps_end: float = 0.05
    decay_fraction: float = 0.7
    rss_weight: float = 0.1
    shaping: float = 1.0
    bonus: float = 20.0
    penalty: float = 20.0
    tabu: float = 0.5
    truth_shadow_db: float = 8.0
    truth_corr_m: float = 6.0
    truth_fast_db: float = 4.0
    max_steps: int | None = None
    params: BeliefParams = field(default_factory=BeliefParams)

    def to_meta(self) -> dict[str, Any]:
        """The settings as plain JSON values (the belief's under `belief`)."""
        out = {k: v for k, v in self.__dict__.items() if k != "params"}
        return {**out, "belief": self.params.to_meta()}

    def __post_init__(self) -> None:
        if self.episodes <= 0:
            raise ValueError(f"episodes must be > 0, got {self.episodes}")
        if self.encoder not in ENCODERS:
            raise ValueError(f"encoder must be one of {', '.join(ENCODERS)}, "
                             f"got {self.encoder!r}")


@dataclass
class TrainedPolicy:
    q: NDArray[np.float32]
    meta: dict[str, Any]
    outcomes: NDArray[np.int8]   # per episode: 1 found, -1 false find, 0 neither


def _eligible(model_dist: NDArray[np.float32], start: int) -> NDArray[np.int64]:
    ok = np.flatnonzero(model_dist[:, start] >= MIN_VICTIM_PATH_M)
    if ok.size == 0:
        raise ValueError("no candidate victim cell is 10 m of path or more from the start")
    return ok


def _receiver_key(mission: Mission) -> dict[str, Any]:
    return {"spacing_m": mission.grid.spacing_m, "frequency_hz": mission.victim.frequency_hz,
            "receiver": mission.uav.receiver.antenna.pattern}


def train_random_victims(missions: list[Mission], config: RandomVictimsConfig, *,
                         cache_dir: str | None = None, progress: bool = True,
                         chunk: int = 100) -> TrainedPolicy:
    """Train one table over `missions` (all of one grid spacing, band and receiver)."""
    keys = {json.dumps(_receiver_key(m), sort_keys=True) for m in missions}
    if len(keys) != 1:
        raise ValueError(f"the missions differ in grid spacing, band or receiver: {keys}")
    t0 = time.perf_counter()
    worlds = []
    for m in missions:
        plan = KnownPlan.of(m)
        model = plan_model_for(m, cache_dir=cache_dir, plan=plan, progress=progress)
        core = BeliefCore(plan=plan, model=model, params=config.params,
                          sensitivity_dbm=m.uav.receiver.sensitivity_dbm,
                          threshold_dbm=found_threshold(m))
        worlds.append((m, plan, model, core, _eligible(model.dist_m, plan.start_cell)))
    n_states = N_STATES[config.encoder]
    q = np.zeros((n_states, 8))
    rng_state = np.array([seed_state(config.seed)], dtype=np.uint64)
    steps = np.zeros(config.episodes, dtype=np.int64)
    outcome = np.zeros(config.episodes, dtype=np.int8)
    decay = int(config.episodes * config.decay_fraction)
    truth = np.array([config.truth_shadow_db, config.truth_corr_m, config.truth_fast_db])
    bar = None
    if progress:
        from sar_common.progress import progress as progress_bar
        bar = progress_bar(total=config.episodes, desc="train random victims", unit="ep",
                           leave=False)
    ep = 0
    turn = 0
    while ep < config.episodes:
        m, plan, model, core, victims = worlds[turn % len(worlds)]
        turn += 1
        end = min(ep + chunk, config.episodes)
        run_unknown_episodes(
            q, model.pred_u8, model.floor_dbm, STEP_DB, model.bias_db, core.next_state,
            core.step_m, plan.xy, core.cand_xy, core.nbr, model.dist_m, victims,
            plan.start_cell, core.p_arr, core.radius, core.declare_m, core.sens,
            core.threshold, truth, ENCODERS.index(config.encoder), ep, end, config.episodes,
            config.max_steps or m.search.max_steps, config.alpha, config.gamma,
            config.eps_start, config.eps_end, decay, config.rss_weight, config.shaping,
            config.bonus, config.penalty, config.tabu, rng_state, steps, outcome)
        if bar is not None:
            bar.update(end - ep)
            tail = outcome[max(0, end - 500):end]
            bar.set_postfix(found=f"{np.mean(tail == 1):.2f}", false=f"{np.mean(tail == -1):.2f}")
        ep = end
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t0
    meta = {"format": FORMAT, "version": VERSION, "victims": "random",
            "encoder": config.encoder, "n_states": n_states, **_receiver_key(missions[0]),
            "belief": config.params.to_meta(),
            "missions": [{"name": m.name, "sha256": m.sha256} for m in missions],
            "hyper": {k: v for k, v in config.to_meta().items() if k != "belief"},
            "episodes": config.episodes, "seed": config.seed,
            "training_wall_s": round(wall, 3),
            "final_found_rate": float(np.mean(outcome[-500:] == 1)),
            "final_false_rate": float(np.mean(outcome[-500:] == -1))}
    return TrainedPolicy(q=q.astype(np.float32), meta=meta, outcomes=outcome)


def save_random_policy(policy: TrainedPolicy, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, q=policy.q, meta=np.array(json.dumps(policy.meta)))
    tmp.replace(path)
    return path


def policy_is_random_victims(path: str | Path) -> bool:
    """True when the file is a policy trained over random victims (cheap: reads the meta)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return json.loads(str(z["meta"])).get("victims") == "random"
    except (OSError, ValueError, KeyError):
        return False


def load_random_policy(path: str | Path, mission: Mission | None = None
                       ) -> tuple[NDArray[np.float32], dict[str, Any]]:
    """(q, meta) of a random-victims policy; ValueError names the file and what is wrong,
    including a mission of another grid spacing, band or receiver."""
    try:
        with np.load(path, allow_pickle=False) as z:
            q = np.asarray(z["q"], dtype=np.float32)
            meta = json.loads(str(z["meta"]))
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"{path}: not a readable policy file ({exc})") from None
    if meta.get("format") != FORMAT or meta.get("victims") != "random":
        raise ValueError(f"{path}: not a random-victims policy (meta.victims = "
                         f"{meta.get('victims')!r})")
    enc = meta.get("encoder")
    if enc not in N_STATES or q.shape != (N_STATES[enc], 8):
        raise ValueError(f"{path}: encoder {enc!r} with a table of shape {q.shape}")
    if mission is not None:
        want = _receiver_key(mission)
        diff = [f"{k}: policy has {meta.get(k)!r}, the mission {v!r}" for k, v in want.items()
                if meta.get(k) != v]
        if diff:
            raise ValueError(f"{path}: trained for another grid, band or receiver: "
                             + "; ".join(diff))
    return q, meta
