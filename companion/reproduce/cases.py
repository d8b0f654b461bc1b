"""The paper's figures, the runs that reproduce them and the ablation's variants.

`run_case` trains one policy on a mission variant and flies it from the mission start; worlds
(the RSS map and the move table) are built once per mission and kept in a cache dict.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["PAPER", "PAPER_RECEIVER", "PLANS", "VARIANTS", "Case", "all_starts", "load_plan",
           "run_case", "world_for"]

# The receiver of every reproduction case: the paper's receiver has no sensitivity limit (its
# RSS map holds a reading everywhere), so ours must not turn weak readings into "no signal"
# (the default -95 dBm of docs/DESIGN.md section 4.6 would): -300 dBm is below any reading the
# plans produce, which keeps the reproduction's maps, training and tables bit-for-bit what they
# were.
PAPER_RECEIVER: dict[str, Any] = {"sensitivity_dbm": -300.0}

# The paper's figures (its Tables II-VI). Time is its "total time" (MATLAB, training included).
PAPER: dict[str, dict[str, Any]] = {
    "II": {"plan": "floorplan1", "start": (25, 5), "target": (45, 90), "episodes": 30000,
           "time_s": 74.7, "path_m": 111.34, "steps": 43},
    "III": {"plan": "floorplan2", "start": (5, 5), "target": (38, 27), "episodes": 30000,
            "time_s": 20.84, "path_m": 45.11, "steps": 19},
    "IV": {"plan": "floorplan1", "start": (5, 5), "target": (45, 90), "episodes": 1000,
           "time_s": 12.56, "path_m": 111.34, "steps": 43},
    "V": {"plan": "floorplan1", "start": (5, 5), "target": (45, 90), "episodes": 30000,
          "time_s": 45.10, "path_m": 111.34, "steps": 43},
    "VI-directional": {"plan": "floorplan1", "start": (45, 90), "target": (5, 7),
                       "episodes": 30000, "time_s": 16.56, "path_m": 50.43, "steps": 20},
    "VI-omni": {"plan": "floorplan1", "start": (45, 90), "target": (5, 7), "episodes": 30000,
                "time_s": 17.10, "path_m": 50.43, "steps": 20},
}

# The ablation: first `paper` with the choices of `default` added one at a time (cumulative),
# then `default` with one choice taken away (leave one out), then two candidates not kept.
_BONUS_COST = {"found_bonus": 100.0, "step_cost_per_m": 2.0}
_CUMULATIVE: tuple[tuple[str, dict[str, Any]], ...] = (
    ("paper (Algorithm 1 verbatim)", {}),
    ("+ found bonus 100 + step cost 2 dB/m", _BONUS_COST),
    ("+ RSS at the best heading", {**_BONUS_COST, "reading": "best_heading"}),
    ("+ gamma = 1", {**_BONUS_COST, "reading": "best_heading", "gamma": 1.0}),
    ("+ alpha = 1", {**_BONUS_COST, "reading": "best_heading", "gamma": 1.0, "alpha": 1.0}),
    ("+ wall penalty learned", {**_BONUS_COST, "reading": "best_heading", "gamma": 1.0,
                                "alpha": 1.0, "learn_blocked": True, "wall_penalty": 10.0}),
    ("+ bootstrap at the step limit (= default)",
     {**_BONUS_COST, "reading": "best_heading", "gamma": 1.0, "alpha": 1.0,
      "learn_blocked": True, "wall_penalty": 10.0, "bootstrap_timeout": True}),
)
VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    *(("paper", label, over) for label, over in _CUMULATIVE),
    ("default", "default", {}),
    ("default", "- RSS at the best heading (flown heading)", {"reading": "flown_heading"}),
    ("default", "- gamma = 1 (mission value 0.95)", {"gamma": 0.95}),
    ("default", "- alpha = 1 (mission value 0.1)", {"alpha": 0.1}),
    ("default", "- step cost", {"step_cost_per_m": 0.0}),
    ("default", "- found bonus", {"found_bonus": 0.0}),
    ("default", "- wall penalty (paper rule for blocked moves)", {"learn_blocked": False}),
    ("default", "- bootstrap at the step limit", {"bootstrap_timeout": False}),
    ("default", "+ optimistic initial values (q_init = 300)", {"q_init": 300.0}),
    ("default", "+ faster epsilon decay (over 10000 episodes)",
     {"epsilon_decay_episodes": 10000}),
)

PLANS = ("floorplan1", "floorplan2")


@dataclass(frozen=True)
class Case:
    """One trained policy flown from one start (plus, optionally, from every start)."""

    label: str
    mission: Any
    algorithm: str
    episodes: int
    train_wall_s: float
    updates: int
    success: bool
    steps: int
    path_m: float
    shortest_m: float
    optimum_m: float
    ratio: float | None
    wall_blocks: int
    penetrations: int
    flight_time_s: float
    flight: Any
    result: Any
    world: Any


def load_plan(name: str, **changes: Any) -> Any:
    """The paper plan `name` (missions/<name>.yaml) with `PAPER_RECEIVER`, then `changes`."""
    from rf_world.mission import load_mission

    root = Path(__file__).resolve().parents[2]
    m = load_mission(root / "missions" / f"{name}.yaml")
    m = m.with_changes(uav={"receiver": PAPER_RECEIVER})
    return m.with_changes(**changes) if changes else m


def world_for(mission: Any, cache: dict[str, Any]) -> Any:
    from companion.training.world import SimWorld

    key = mission.sha256
    if key not in cache:
        cache[key] = SimWorld.build(mission)
    return cache[key]


def run_case(label: str, mission: Any, algorithm: str, cache: dict[str, Any], *,
             episodes: int | None = None, seed: int | None = None, starts: str = "mission",
             **overrides: Any) -> Case:
    """Train on `mission` with `algorithm` (and overrides), fly the policy from the start."""
    from companion.evaluation.starts import evaluate
    from companion.training import TrainConfig, train

    world = world_for(mission, cache)
    if episodes is not None and "epsilon_decay_episodes" not in overrides:
        # Keep the schedule's shape: decay over the same fraction of the run as the mission.
        t = mission.training
        overrides["epsilon_decay_episodes"] = round(t.epsilon.decay_episodes * episodes
                                                    / t.episodes)
    cfg = TrainConfig.from_mission(mission, algorithm=algorithm, episodes=episodes, seed=seed,
                                   starts=starts, **overrides)
    result = train(cfg, mission, world=world)
    ev = evaluate(world, result.policy, "mission", baselines=False)
    row, flight = ev.rows["q_policy"][0], ev.flights["q_policy"][0]
    return Case(label=label, mission=mission, algorithm=algorithm, episodes=cfg.episodes,
                train_wall_s=result.wall_s, updates=result.updates, success=row.success,
                steps=row.steps, path_m=row.path_m, shortest_m=row.shortest_m,
                optimum_m=row.optimum_m, ratio=row.ratio, wall_blocks=row.wall_blocks,
                penetrations=row.wall_penetrations, flight_time_s=row.flight_time_s,
                flight=flight, result=result, world=world)


def all_starts(world: Any, policy: Any) -> Any:
    from companion.evaluation.starts import evaluate

    return evaluate(world, policy, "all", baselines=False).summaries["q_policy"]
