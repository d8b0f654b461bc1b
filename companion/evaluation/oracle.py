"""The cell oracle: the paper's cell Q-policy trained on the true victim, flown as a `Searcher`.

It knows the answer, so it shows the price of not knowing where the victim is. It is trained
(companion.training, the `default` algorithm, random starts) on the truth's local-mean map (the
victim's mean map plus this world's shadowing field) with the episodes ending exactly on the
truly-found cells: there the readings are raised to the found threshold, everywhere else capped
just below it. In flight it flies the greedy action of its cell; a move the plan refuses is
replaced by a random action not yet refused at this cell; it declares the victim found on
arrival at a truly-found cell. (Stopping on a single reading instead, the paper's rule, makes
it a measure of that rule: under 6 dB shadowing, Rician fading and 2 dB noise such a stop fires
metres away from the victim.)

Training takes a fraction of a second per victim (`DEFAULT_EPISODES` episodes), and the
trained table is cached per victim and world in the `OracleTrainer`.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.evaluation.truth import TruthMap, TruthWorld
from companion.search.api import Choice, Observed
from companion.search.plan import KnownPlan

__all__ = ["DEFAULT_EPISODES", "CellOracle", "OracleTrainer"]

DEFAULT_EPISODES = 30000
"""Training episodes per victim (the paper's count; about 0.1 s on floorplan1). Measured on
floorplan1: 10000 random-start episodes leave some far victims unlearnt from the start,
30000 learn them. A table whose greedy flight from the start does not find the victim in
its own training world is trained again with `RETRAIN_FACTOR` times the episodes."""

RETRAIN_FACTOR = 4


class CellOracle:
    """A cell Q-table (trained for one victim) as a `Searcher`; `q` None: it cannot search."""

    name = "cell_oracle"

    def __init__(self, *, plan: KnownPlan, q: NDArray[np.float32] | None,
                 found: NDArray[np.bool_], why_not: str = "") -> None:
        self._plan = plan
        self._q = q
        self._found = found
        self._why_not = why_not
        self._rng = np.random.default_rng(0)
        self._refused: set[int] = set()
        self._at = -1

    def reset(self, cell: int, heading_deg: float, rng: np.random.Generator) -> None:
        self._rng = rng
        self._refused = set()
        self._at = cell

    def decide(self, obs: Observed) -> Choice:
        if self._q is None:
            return Choice("give_up", reason=self._why_not)
        if obs.cell != self._at:
            self._refused = set()
            self._at = obs.cell
        if obs.blocked:
            self._refused.add(int(round(obs.heading_deg / 45.0)) % 8)
            left = [a for a in self._plan.allowed(obs.cell) if a not in self._refused]
            if not left:
                return Choice("give_up", reason="every move from this cell is refused")
            return Choice("move", int(left[int(self._rng.integers(len(left)))]))
        if self._found[obs.cell]:
            return Choice("found", reason="a truly-found cell (the oracle knows)")
        row = self._q[obs.cell].copy()
        row[list(self._refused)] = -np.inf
        return Choice("move", int(np.argmax(row)))


def _answer_map(truth: TruthWorld) -> TruthMap:
    """The truth's local-mean map with its found cells made the truly-found ones: readings
    raised to the threshold there and capped 0.01 dB below it everywhere else."""
    m = truth.truth_map()
    thr = m.threshold_dbm
    found = truth.true_found.reshape(m.found.shape)
    rss = np.where(found[None], np.maximum(m.rss_dbm, thr), np.minimum(m.rss_dbm, thr - 0.01))
    return TruthMap(rss_dbm=rss.astype(np.float32), found=found, free=m.free,
                    threshold_dbm=thr)


def _finds(world: Any, q: NDArray[np.float32], start: int) -> bool:
    """Whether the greedy flight of `q` from `start` finds the victim in its training world
    (the reading at the heading flown reaches the threshold) within the step limit."""
    s = start
    for _ in range(world.mission.search.max_steps):
        a = int(np.argmax(q[s]))
        nxt = int(world.next_state[s, a])
        if nxt < 0:
            return False
        s = nxt
        if world.rss[a % world.n_headings, s] >= world.threshold_dbm:
            return True
    return False


class OracleTrainer:
    """Trains (and caches) one cell policy per victim and world."""

    def __init__(self, *, episodes: int = DEFAULT_EPISODES, seed: int = 0) -> None:
        if episodes <= 0:
            raise ValueError(f"oracle episodes must be > 0, got {episodes}")
        self.episodes = episodes
        self.seed = seed
        self._cache: dict[tuple[Any, ...], tuple[NDArray[np.float32] | None, str]] = {}
        self.train_s: list[float] = []
        self._bases: dict[str, Any] = {}
        self.retrained = 0

    def _key(self, truth: TruthWorld) -> tuple[Any, ...]:
        return (truth.mission.sha256, truth.world_seed, truth.draw, truth.engine)

    def searcher(self, truth: TruthWorld) -> CellOracle:
        key = self._key(truth)
        if key not in self._cache:
            self._cache[key] = self._train(truth)
        q, why = self._cache[key]
        return CellOracle(plan=truth.plan, q=q, found=truth.true_found, why_not=why)

    def _train(self, truth: TruthWorld) -> tuple[NDArray[np.float32] | None, str]:
        from companion.training import SimWorld, TrainConfig, train
        from rf_world.errors import RfWorldError

        mission = truth.mission
        try:
            world = self._world(truth, SimWorld)
        except RfWorldError as exc:  # NoFoundCellError: the search could not end
            return None, str(exc)
        if not np.isfinite(world.shortest_m[truth.plan.start_cell]):
            return None, "no truly-found cell is reachable from the start"
        cfg = TrainConfig.from_mission(mission, starts="random", episodes=self.episodes,
                                       epsilon_decay_episodes=int(0.8 * self.episodes),
                                       seed=self.seed, algorithm="default")
        t0 = time.perf_counter()
        try:
            q = train(cfg, mission, world=world, chunk_episodes=self.episodes).policy.q
            if not _finds(world, q, truth.plan.start_cell):
                self.retrained += 1
                more = dataclasses.replace(cfg, episodes=RETRAIN_FACTOR * cfg.episodes,
                                           epsilon_decay_episodes=RETRAIN_FACTOR
                                           * cfg.epsilon_decay_episodes)
                q = train(more, mission, world=world, chunk_episodes=more.episodes).policy.q
        except ValueError as exc:
            return None, str(exc)
        self.train_s.append(time.perf_counter() - t0)
        return q, ""

    def _world(self, truth: TruthWorld, sim_world: Any) -> Any:
        """The training world of `truth`: built once per plan, then only its readings, found
        cells and distances replaced (the grid and its move table are the plan's)."""
        rss_map = _answer_map(truth)
        base = self._bases.get(truth.plan.mission.sha256)
        if base is None:
            base = sim_world.build(truth.mission, rss_map)
            self._bases[truth.plan.mission.sha256] = base
            return base
        rss = np.ascontiguousarray(rss_map.rss_dbm.reshape(rss_map.rss_dbm.shape[0], -1),
                                   dtype=np.float64)
        found = rss_map.found.reshape(-1) & truth.plan.free
        return dataclasses.replace(base, mission=truth.mission, rss_map=rss_map, rss=rss,
                                   start_rss=rss.max(axis=0),
                                   threshold_dbm=float(rss_map.threshold_dbm), found=found,
                                   shortest_m=truth.plan.path_m(found))

    def describe(self) -> dict[str, Any]:
        """What the notes of an evaluation say about the oracle."""
        return {"algorithm": "default", "starts": "random", "episodes": self.episodes,
                "seed": self.seed, "trained": len(self.train_s),
                "retrained_x4": self.retrained,
                "train_s_median": float(np.median(self.train_s)) if self.train_s else None,
                "map": "the victim's mean map plus the world's shadowing field, ending on "
                       "the truly-found cells",
                "stop": "on arrival at a truly-found cell"}
