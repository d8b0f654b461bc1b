"""A Gymnasium environment of the search: `gymnasium.make("uav_rf_sar/Search-v0", ...)`.

Importing this module registers the id (Gymnasium 1.x has no entry-point plugins any more, so
`gymnasium.make("companion.gym_env:uav_rf_sar/Search-v0", ...)` imports it for you):

    env = gymnasium.make("uav_rf_sar/Search-v0", mission="missions/floorplan1.yaml",
                         victims="random")
    obs, info = env.reset(seed=0)

The drone moves between the navigation cells of the mission's known plan with the training's
step rules (`companion.world.transition`: the move table, a move into a wall replaced by a
random other allowed action as in the paper's Algorithm 1, the reading at the heading flown).

The class docstring says what `reset` and `step` return. The truth of an episode (a victim and
one realisation of the radio) is `companion.evaluation.truth.TruthWorld`, the one the
evaluation judges every searcher in.
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path
from typing import Any, Literal

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.search.api import Choice, Observed
from companion.search.levels import MIN_VICTIM_PATH_M, found_threshold
from companion.search.plan import KnownPlan
from companion.world.transition import (
    action_count,
    allowed_actions,
    move,
    reading,
    replacement,
)
from rf_world.mission import Mission, load_mission

__all__ = ["ENV_ID", "FOUND", "SearchEnv", "action_of", "register"]

ENV_ID = "uav_rf_sar/Search-v0"
FOUND = 8
"""The action that declares the victim found."""
RSS_HIGH_DBM = 30.0


class SearchEnv(gymnasium.Env[dict[str, Any], np.int64]):
    """The search of one mission's known plan for a victim the drone does not know.

    ## Action Space
    `Discrete(9)`: 0..7 the moves N, NE, E, SE, S, SW, W, NW (docs/DESIGN.md section 2) to the next
    navigation cell, 8 (`FOUND`) declare the victim found here, which ends the episode. A move
    into a wall is replaced by a random other allowed move (the paper's Algorithm 1).

    ## Observation Space
    A `Dict` of what the drone observes, never the victim's position: `rss_dbm` (`Box`, dBm,
    the reading after the last move with the world's shadowing, fading and noise, clipped
    below at the receiver's sensitivity), `no_signal` (1: below the sensitivity), `heading`
    (the move last flown: the receiver's boresight), `cell` (the navigation cell on the known
    plan, iy*nx + ix), `blocked` (1: the chosen move met a wall and was replaced). At reset the
    drone yaws once around and reports its best heading.

    ## Rewards
    The paper's RSS difference in dB between the cell reached and the last (local means: path
    model plus shadowing, no fading or noise; no signal counts as the sensitivity), plus
    `found_bonus` for a declaration within `search.found_radius_m` of the victim (judged on the
    truth) or minus `false_find_penalty` for one farther away.

    ## Episode End
    Terminated by `FOUND`; truncated after `search.max_steps` actions.

    ## Info
    `observed` (the searcher contract's `Observed` of the last observation: a
    `companion.search` searcher drives the environment with `action_of(searcher.decide(
    info["observed"]))`), `xy` (the cell's centre, plan metres), `steps`, `path_m`,
    `wall_blocks`, and `action_mask`
    (`int8[9]`, Gymnasium's convention, e.g. `env.action_space.sample(mask=info["action_mask"])`):
    1 for each move that does not meet a wall on the known plan, and 1 for `FOUND` only where
    the last reading reaches the mission's found threshold (`threshold_dbm`, derived from the
    mission as the stop rule's level, not from the truth). `step` adds `flown_action` after a
    move, and `declared`, `success`, `false_find` after a declaration (the outcome, judged on the
    truth, known once the episode is over). With `info_truth=True` it also holds the truth:
    `victim_xy` and `distance_m` (horizontal, cell centre to victim); leave it off for training,
    or the victim leaks into what a learner sees.

    ## What a random policy does
    `FOUND` is one action in nine: uniform random actions (`env.action_space.sample()`) end an
    episode after 9 steps on average (8.1 measured over 100), nearly always with a false find,
    so RL code that explores uniformly learns first that declaring is bad. Sampling with the
    mask declares only where the reading passes the threshold: such a random walk runs until
    then or `max_steps` (`tests/companion_training/test_gym_env.py` measures both).

    ## Victims and the world
    `victims="mission"` puts the victim where the mission says; `"random"` draws one per reset
    from `np_random` among free cells reachable from the start and at least 10 m of path away
    (docs/DESIGN.md section 9). Each reset builds the episode's `TruthWorld` with a world seed drawn
    from `np_random` (its shadowing field), and fading and noise per reading come from
    `np_random` too, so `reset(seed=...)` makes an episode reproducible. Mean maps per victim
    are rf_world's (`cache_dir`, cached on disk).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, *, mission: Mission | str | PathLike[str],
                 victims: Literal["random", "mission"] = "random",
                 found_bonus: float = 100.0, false_find_penalty: float = 100.0,
                 info_truth: bool = False, cache_dir: str | PathLike[str] | None = None,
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
        self.victims = victims
        self.found_bonus = float(found_bonus)
        self.false_find_penalty = float(false_find_penalty)
        self.info_truth = bool(info_truth)
        self._cache_dir = cache_dir

        m = self.mission
        self.plan = KnownPlan.of(m)
        self.sensitivity_dbm = float(m.uav.receiver.sensitivity_dbm)
        self.found_radius_m = float(m.search.found_radius_m)
        self.max_steps = int(m.search.max_steps)
        self.start_cell = self.plan.start_cell
        self._nxt = np.ascontiguousarray(self.plan.next_state, dtype=np.int64)
        self._draw = WorldDraw.of(m)
        from_start = self.plan.path_m(np.arange(self.plan.n_cells) == self.start_cell)
        self.victim_cells = np.flatnonzero(np.isfinite(from_start)
                                           & (from_start >= MIN_VICTIM_PATH_M - 1e-9))
        if victims == "random" and self.victim_cells.size == 0:
            raise ValueError(f"mission {m.name!r}: no free cell reachable from uav.start is "
                             f"{MIN_VICTIM_PATH_M:g} m of path away (no victim to draw)")
        self._mission_victim = m.victim_xy() if victims == "mission" else None
        any_victim = self._mission_victim or tuple(self.plan.xy[self.victim_cells[0]])
        self.threshold_dbm = float(found_threshold(
            m.with_changes(victim={"position": tuple(map(float, any_victim))})))
        """The stop rule's level (dBm): it depends on the mission's powers, heights and
        antennas, not on where the victim is."""

        self.action_space = spaces.Discrete(9)
        self.observation_space = spaces.Dict({
            "rss_dbm": spaces.Box(self.sensitivity_dbm, RSS_HIGH_DBM, (1,), np.float32),
            "no_signal": spaces.Discrete(2),
            "heading": spaces.Discrete(8),
            "cell": spaces.Discrete(self.plan.n_cells),
            "blocked": spaces.Discrete(2),
        })
        # Episode state, set by reset(). `world` and `victim_xy` are the truth: never observed.
        self.world: TruthWorld | None = None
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

    def _draw_world(self) -> None:
        rng = self.np_random
        if self._mission_victim is not None:
            victim = self._mission_victim
        else:
            cell = int(self.victim_cells[rng.integers(self.victim_cells.size)])
            victim = (float(self.plan.xy[cell, 0]), float(self.plan.xy[cell, 1]))
        self.world = TruthWorld(mission=self.mission, victim_xy=victim,
                                world_seed=int(rng.integers(2**63 - 1)), draw=self._draw,
                                cache_dir=self._cache_dir, plan=self.plan)
        self.victim_xy = self.world.victim_xy
        # The local mean, no signal counting as the sensitivity (the reward's reading).
        local = np.nan_to_num(self.world.local_mean_dbm, nan=self.sensitivity_dbm)
        self._mean = np.maximum(local, self.sensitivity_dbm)

    def _sample(self, heading: int) -> tuple[float, bool]:
        """One reading at the current cell and heading: (dBm clipped, no signal)."""
        assert self.world is not None  # noqa: S101 - reset() drew it
        value = self.world.reading(self._cell, 45.0 * heading, self.np_random)
        if value is None:
            return self.sensitivity_dbm, True
        return min(value, RSS_HIGH_DBM), False

    def _observe(self, blocked: bool) -> dict[str, Any]:
        rss, silent = self._sample(self._heading)
        self._obs = {"rss_dbm": np.array([rss], dtype=np.float32), "no_signal": int(silent),
                     "heading": self._heading, "cell": self._cell, "blocked": int(blocked)}
        return self._obs

    def action_mask(self) -> NDArray[np.int8]:
        """int8[9]: the moves that meet no wall from the drone's cell, and `FOUND` where the
        last reading reaches `threshold_dbm` (what the drone knows: its plan and reading)."""
        mask = np.zeros(FOUND + 1, dtype=np.int8)
        mask[:FOUND] = self._nxt[self._cell] >= 0
        obs = self._obs
        if obs is not None and not obs["no_signal"] and \
                float(obs["rss_dbm"][0]) >= self.threshold_dbm:
            mask[FOUND] = 1
        return mask

    def observed(self) -> Observed:
        """What the drone observed last as the searcher contract's `Observed`
        (`companion.search.api`): a `Searcher` drives the environment with
        `action_of(searcher.decide(info["observed"]))`."""
        obs = self._obs
        assert obs is not None  # noqa: S101 - reset() observed
        rss = None if obs["no_signal"] else float(obs["rss_dbm"][0])
        # blocked is False: the environment replaced a refused move (Algorithm 1) and the
        # drone is where that move took it, not back in its cell facing the wall
        return Observed(int(obs["cell"]), 45.0 * int(obs["heading"]), rss, False)

    def _info(self, **extra: Any) -> dict[str, Any]:
        x, y = self.plan.xy[self._cell]
        info = {"xy": (float(x), float(y)), "steps": self._steps, "path_m": self._path_m,
                "wall_blocks": self._blocks, "action_mask": self.action_mask(),
                "observed": self.observed(), **extra}
        if self.info_truth:
            info.update(victim_xy=self.victim_xy, distance_m=self.distance_m())
        return info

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
            assert self.world is not None  # noqa: S101 - reset() drew it
            true_find = bool(self.world.true_found[self._cell])  # the evaluation's rule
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


def action_of(choice: Choice) -> int:
    """The environment's action for a searcher's `Choice`: its move, or `FOUND` (a give-up
    has no action: ValueError)."""
    if choice.kind == "found":
        return FOUND
    if choice.kind == "move":
        return int(choice.action)
    raise ValueError(f"a {choice.kind!r} choice has no action in the environment")


def register() -> None:
    """Register `uav_rf_sar/Search-v0` with Gymnasium (idempotent)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="companion.gym_env:SearchEnv")


register()
