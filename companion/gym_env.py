"""A Gymnasium environment of the search: `gymnasium.make("uav_rf_sar/Search-v0", ...)`.

Importing this module registers the id (Gymnasium 1.x has no entry-point plugins any more, so
`gymnasium.make("companion.gym_env:uav_rf_sar/Search-v0", ...)` imports it for you):

    env = gymnasium.make("uav_rf_sar/Search-v0", mission="missions/floorplan1.yaml",
                         victims="random")
    obs, info = env.reset(seed=0)

The drone moves between the navigation cells of the mission's known plan with the training's
step rules (`companion.world.transition`: the move table, a move into a wall replaced by a
random other allowed action as in the paper's Algorithm 1, the reading at the heading flown).

Actions, `Discrete(9)`: 0..7 the moves N, NE, E, SE, S, SW, W, NW (docs/DESIGN.md section 2),
8 declare the victim found here (ends the episode).

Observations, a `Dict` of what the drone observes, never the victim's position:
- `rss_dbm`: `Box(sensitivity, 30, (1,), float32)`, the reading after the last move (dBm) with
  the world's shadowing, fading and noise, clipped below at the receiver's sensitivity;
- `no_signal`: `Discrete(2)`, 1 when the reading is below the sensitivity (no signal);
- `heading`: `Discrete(8)`, the action last flown (the receiver's boresight);
- `cell`: `Discrete(n_cells)`, the navigation cell on the known plan (iy*nx + ix);
- `blocked`: `Discrete(2)`, 1 when the chosen move met a wall (and was replaced).
At reset the drone yaws once around and reports its best heading, as in training.

Reward: the paper's RSS difference in dB between the cell reached and the last (the local mean:
path model plus shadowing, without the per-sample fading and noise, no signal counting as the
sensitivity), plus `found_bonus` for a declaration within `search.found_radius_m` of the victim
(judged on the truth) or minus `false_find_penalty` for one farther away. Episodes are truncated
after `search.max_steps` actions.

Victims: `"mission"` puts the victim where the mission says; `"random"` draws one per reset from
`np_random` among free cells reachable from the start and at least 10 m of path away (docs/DESIGN.md
section 9). The world's random draws (a fresh shadowing field per reset, fading and noise per
reading) come from `np_random` too, so `reset(seed=...)` makes an episode reproducible. The mean
RSS for a victim is rf_world's map (`rf_world.maps.map_for`, cached on disk) of the mission with
the victim there and the shadowing and sensitivity taken out (they are applied here), kept in an
in-memory LRU as well.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from os import PathLike
from pathlib import Path
from typing import Any, Literal

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from companion.search.levels import MIN_VICTIM_PATH_M
from companion.search.plan import KnownPlan
from companion.world.transition import (
    action_count,
    allowed_actions,
    move,
    reading,
    replacement,
)
from rf_world.maps import map_for
from rf_world.mission import Mission, load_mission
from rf_world.radio.stochastic import ShadowingField, sample_rss_dbm

__all__ = ["ENV_ID", "FOUND", "SearchEnv", "register"]

ENV_ID = "uav_rf_sar/Search-v0"
FOUND = 8
"""The action that declares the victim found."""
RSS_HIGH_DBM = 30.0
_NO_SENSITIVITY_DBM = -400.0  # the mean map keeps every level; the sensitivity is applied here


class SearchEnv(gymnasium.Env[dict[str, Any], np.int64]):
    """The search of one mission's known plan (see the module docstring)."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, *, mission: Mission | str | PathLike[str],
                 victims: Literal["random", "mission"] = "random",
                 found_bonus: float = 100.0, false_find_penalty: float = 100.0,
                 cache_dir: str | PathLike[str] | None = None, map_cache_size: int = 256,
                 render_mode: str | None = None) -> None:
        if isinstance(mission, Mission):
            self.mission = mission
        elif isinstance(mission, str | PathLike):
            self.mission = load_mission(Path(mission))
        else:
            raise TypeError(f"mission: expected a Mission or a path, got {type(mission)!r}")
        if victims not in ("random", "mission"):
            raise ValueError(f"victims: expected 'random' or 'mission', got {victims!r}")
        if render_mode is not None:
            raise ValueError(f"render_mode: none is supported, got {render_mode!r}")
        if map_cache_size < 1:
            raise ValueError(f"map_cache_size: expected >= 1, got {map_cache_size}")
        self.victims = victims
        self.found_bonus = float(found_bonus)
        self.false_find_penalty = float(false_find_penalty)
        self._cache_dir = cache_dir
        self._cache_size = int(map_cache_size)
        self._maps: OrderedDict[int, NDArray[np.float64]] = OrderedDict()

        m = self.mission
        self.plan = KnownPlan.of(m)
        self.sensitivity_dbm = float(m.uav.receiver.sensitivity_dbm)
        self.found_radius_m = float(m.search.found_radius_m)
        self.max_steps = int(m.search.max_steps)
        self.start_cell = self.plan.start_cell
        self._nxt = np.ascontiguousarray(self.plan.next_state, dtype=np.int64)
        self._mean_mission = m.with_changes(
            radio={"shadowing": {"sigma_db": 0.0}},
            uav={"receiver": {"sensitivity_dbm": _NO_SENSITIVITY_DBM}})
        from_start = self.plan.path_m(np.arange(self.plan.n_cells) == self.start_cell)
        self.victim_cells = np.flatnonzero(np.isfinite(from_start)
                                           & (from_start >= MIN_VICTIM_PATH_M - 1e-9))
        if victims == "random" and self.victim_cells.size == 0:
            raise ValueError(f"mission {m.name!r}: no free cell reachable from uav.start is "
                             f"{MIN_VICTIM_PATH_M:g} m of path away (no victim to draw)")
        self._mission_victim = m.victim_xy() if victims == "mission" else None

        self.action_space = spaces.Discrete(9)
        self.observation_space = spaces.Dict({
            "rss_dbm": spaces.Box(self.sensitivity_dbm, RSS_HIGH_DBM, (1,), np.float32),
            "no_signal": spaces.Discrete(2),
            "heading": spaces.Discrete(8),
            "cell": spaces.Discrete(self.plan.n_cells),
            "blocked": spaces.Discrete(2),
        })
        # Episode state, set by reset().
        self.victim_xy: tuple[float, float] = (math.nan, math.nan)
        self._mean: NDArray[np.float64] = np.zeros((1, self.plan.n_cells))
        self._cell = self.start_cell
        self._heading = 0
        self._prev = 0.0
        self._steps = 0
        self._blocks = 0
        self._path_m = 0.0
        self._obs: dict[str, Any] | None = None

    # ---- the world of an episode ------------------------------------------------------------

    def mean_rss_dbm(self, victim_xy: tuple[float, float]) -> NDArray[np.float64]:
        """[H, n_cells] deterministic mean RSS (dBm) with the victim at `victim_xy` (cached)."""
        key = self.plan.cell_of(*victim_xy) if self.victims == "random" else -1
        hit = self._maps.get(key)
        if hit is not None:
            self._maps.move_to_end(key)
            return hit
        mission = self._mean_mission.with_changes(
            victim={"position": (float(victim_xy[0]), float(victim_xy[1]))})
        rss = np.asarray(map_for(mission, self._cache_dir).rss_dbm, dtype=np.float64)
        rss = np.where(np.isnan(rss), _NO_SENSITIVITY_DBM, rss).reshape(rss.shape[0], -1)
        self._maps[key] = rss
        if len(self._maps) > self._cache_size:
            self._maps.popitem(last=False)
        return rss

    def _draw_world(self) -> None:
        rng = self.np_random
        if self._mission_victim is not None:
            self.victim_xy = self._mission_victim
        else:
            cell = int(self.victim_cells[rng.integers(self.victim_cells.size)])
            self.victim_xy = (float(self.plan.xy[cell, 0]), float(self.plan.xy[cell, 1]))
        mean = self.mean_rss_dbm(self.victim_xy)
        sh = self.mission.radio.shadowing
        if sh.sigma_db > 0:
            field = ShadowingField(self.mission.floorplan.size_m, sh.sigma_db, sh.corr_m, rng,
                                   spacing_m=self.plan.spacing_m)
            mean = mean + field(self.plan.xy)[None, :]
        # The local mean, no signal counting as the sensitivity (the reward's reading).
        self._mean = np.maximum(mean, self.sensitivity_dbm)

    def _sample(self, heading: int) -> tuple[float, bool]:
        """One reading at the current cell and heading: (dBm clipped, no signal)."""
        radio = self.mission.radio
        mean = self._mean[heading % self._mean.shape[0], self._cell]
        value = float(sample_rss_dbm(np.array([mean]), self.np_random, fading=radio.fading,
                                     rician_k_db=radio.rician_k_db,
                                     noise_db=radio.noise_db)[0])
        if value < self.sensitivity_dbm:
            return self.sensitivity_dbm, True
        return min(value, RSS_HIGH_DBM), False

    def _observe(self, blocked: bool) -> dict[str, Any]:
        rss, silent = self._sample(self._heading)
        self._obs = {"rss_dbm": np.array([rss], dtype=np.float32), "no_signal": int(silent),
                     "heading": self._heading, "cell": self._cell, "blocked": int(blocked)}
        return self._obs

    def _info(self, **extra: Any) -> dict[str, Any]:
        x, y = self.plan.xy[self._cell]
        return {"victim_xy": self.victim_xy, "xy": (float(x), float(y)),
                "steps": self._steps, "path_m": self._path_m, "wall_blocks": self._blocks,
                "distance_m": self.distance_m(), **extra}

    def distance_m(self) -> float:
        """Horizontal distance (m) from the drone's cell centre to the victim (the truth)."""
        x, y = self.plan.xy[self._cell]
        return float(math.hypot(x - self.victim_xy[0], y - self.victim_xy[1]))

    # ---- the Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        self._draw_world()
        self._cell = self.start_cell
        self._heading = int(np.argmax(self._mean[:, self._cell])) \
            if self._mean.shape[0] == 8 else 0
        self._prev = reading(self._mean, self._heading, self._cell)
        self._steps = 0
        self._blocks = 0
        self._path_m = 0.0
        return self._observe(False), self._info()

    def step(self, action: np.int64 | int) -> tuple[dict[str, Any], float, bool, bool,
                                                    dict[str, Any]]:
        a = int(action)
        if not 0 <= a <= FOUND:
            raise ValueError(f"action must be in 0..8, got {action!r}")
        self._steps += 1
        truncated = self._steps >= self.max_steps
        if a == FOUND:
            true_find = self.distance_m() <= self.found_radius_m + 1e-9
            reward = self.found_bonus if true_find else -self.false_find_penalty
            obs = self._obs if self._obs is not None else self._observe(False)
            return obs, reward, True, False, self._info(declared=True, success=true_find,
                                                        false_find=not true_find)
        c2 = move(self._nxt, self._cell, a)
        blocked = c2 < 0
        if blocked:
            # Algorithm 1: a random other allowed action (the training's rule).
            self._blocks += 1
            options, refused = allowed_actions(self._nxt, self._cell), 1 << a
            left = action_count(options & ~refused)
            if left == 0:  # a cell with no way out: the drone stays
                obs = self._observe(True)
                return obs, 0.0, False, truncated, self._info(flown_action=-1)
            a = replacement(options, refused, int(self.np_random.integers(left)))
            c2 = move(self._nxt, self._cell, a)
        self._cell, self._heading = c2, a
        self._path_m += float(self.plan.step_m[a])
        now = reading(self._mean, a, c2)
        reward = now - self._prev
        self._prev = now
        return self._observe(blocked), reward, False, truncated, self._info(flown_action=a)


def register() -> None:
    """Register `uav_rf_sar/Search-v0` with Gymnasium (idempotent)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="companion.gym_env:SearchEnv")


register()
