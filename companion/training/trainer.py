"""`train(config, mission)`: run the JIT Q-learning loop on a mission's world, return a policy."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from companion.policy import CellEncoder, GridMeta, Policy, PolicyExpectation, PolicyMeta
from companion.training.config import TrainConfig
from companion.training.kernel import run_episodes
from companion.training.rng import seed_state
from companion.training.world import RssMapLike, SimWorld
from rf_world.mission import Mission

__all__ = ["TrainResult", "expectation_for", "grid_meta", "mission_summary", "train"]


@dataclass(frozen=True, eq=False)
class TrainResult:
    """A trained policy and how training went (per-episode curves, timing, counts)."""

    policy: Policy
    config: TrainConfig
    steps: NDArray[np.int32]  # [episodes]
    returns: NDArray[np.float64]  # [episodes], undiscounted sum of rewards
    found: NDArray[np.bool_]  # [episodes]
    wall_s: float  # training loop only, JIT compilation excluded
    compile_s: float  # JIT compilation or cache load
    updates: int  # Q-updates done
    blocks: int  # blocked moves attempted

    @property
    def updates_per_s(self) -> float:
        return self.updates / self.wall_s if self.wall_s > 0 else float("inf")


def grid_meta(mission: Mission) -> GridMeta:
    """The policy's grid of `mission`: the same alignment as `rf_world.grid.GridSpec`."""
    return GridMeta.aligned(mission.floorplan.size_m, mission.grid.spacing_m, mission.uav.start)


def mission_summary(mission: Mission) -> dict[str, object]:
    """A few world facts recorded in the policy, so that a refusal can name what differs."""
    victim = mission.victim.position
    return {"victim_position": None if victim is None else list(victim),
            "frequency_hz": mission.victim.frequency_hz,
            "tx_antenna": mission.victim.antenna.pattern,
            "rx_antenna": mission.uav.receiver.antenna.pattern,
            "uav_start": list(mission.uav.start),
            "size_m": list(mission.floorplan.size_m),
            "spacing_m": mission.grid.spacing_m}


def expectation_for(mission: Mission, encoder: str = "cell") -> PolicyExpectation:
    """What a policy flown on `mission` must have been trained for."""
    return PolicyExpectation(mission_name=mission.name, mission_sha256=mission.sha256,
                             mission_summary=mission_summary(mission), grid=grid_meta(mission),
                             encoder=encoder)


def train(config: TrainConfig, mission: Mission, *, rss_map: RssMapLike | None = None,
          world: SimWorld | None = None, progress: Callable[[int], None] | None = None,
          chunk_episodes: int = 1000) -> TrainResult:
    """Train a Q-table on `mission`'s simulated world; deterministic under `config.seed`.

    `progress(n)` is called after every chunk of n episodes (a progress bar's update).
    """
    world = world or SimWorld.build(mission, rss_map)
    if config.starts == "random":
        starts = world.search_starts()
    else:
        starts = np.array([world.mission_start], dtype=np.int64)
    if starts.size == 0:
        raise ValueError(f"mission {mission.name!r}: no start cell from which the victim "
                         "can be reached")
    n = config.episodes
    # The policy state of each navigation cell; the table is sized by the encoder.
    encoder = CellEncoder(grid_meta(mission))
    cell_state = encoder.cell_states()
    if cell_state.shape != (world.n_states,):
        raise ValueError(f"encoder {encoder.name!r} has {cell_state.shape} cell states, the "
                         f"world {world.n_states} cells")
    q = np.full((encoder.n_states, 8), config.q_init, dtype=np.float64)
    rng_state = np.array([seed_state(config.seed)], dtype=np.uint64)
    steps = np.zeros(n, dtype=np.int32)
    returns = np.zeros(n, dtype=np.float64)
    found = np.zeros(n, dtype=np.bool_)
    counters = np.zeros(2, dtype=np.int64)

    rss = world.rss if config.reading == "flown_heading" else world.start_rss[None, :]

    def run(ep_from: int, ep_to: int) -> None:
        run_episodes(q, world.next_state, cell_state, rss, world.rss, world.start_rss,
                     world.threshold_dbm, world.step_len_m, starts, config.starts == "random",
                     ep_from, ep_to, config.max_steps, config.alpha, config.gamma,
                     config.epsilon_start, config.epsilon_end, config.epsilon_decay_episodes,
                     config.found_bonus, config.step_cost_per_m, config.wall_penalty,
                     config.learn_blocked, config.bootstrap_timeout, rng_state, steps, returns,
                     found, counters)

    t0 = time.perf_counter()
    run(0, 0)  # compile (or load the cache) without touching the state
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for ep_from in range(0, n, chunk_episodes):
        ep_to = min(n, ep_from + chunk_episodes)
        run(ep_from, ep_to)
        if progress is not None:
            progress(ep_to - ep_from)
    wall_s = time.perf_counter() - t0

    rx = mission.uav.receiver.antenna.pattern
    meta = PolicyMeta(
        encoder=config.encoder, grid=grid_meta(mission), mission_name=mission.name,
        mission_sha256=mission.sha256, mission_summary=mission_summary(mission),
        antenna=rx, frequency_hz=float(mission.victim.frequency_hz),
        threshold_dbm=world.threshold_dbm, algorithm=config.algorithm, hyper=config.hyper(),
        episodes=n, seed=config.seed, train_wall_s=wall_s,
        extra={"starts": config.starts, "n_start_cells": int(starts.size),
               "compile_s": compile_s, "q_updates": int(counters[0]),
               "wall_blocks": int(counters[1]),
               "episodes_found": int(found.sum()),
               "start_reading": "best heading at take-off",
               "rng": "splitmix64"})
    policy = Policy(q=q.astype(np.float32), meta=meta)
    return TrainResult(policy=policy, config=config, steps=steps, returns=returns, found=found,
                       wall_s=wall_s, compile_s=compile_s, updates=int(counters[0]),
                       blocks=int(counters[1]))
