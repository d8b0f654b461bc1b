"""Training configuration: one frozen dataclass, a docstring under every field (the `--help`).

`TrainConfig.from_mission(mission, **overrides)` takes the mission's `training` section (and
`search.max_steps`) as defaults, fills the reward and exploration options from the named
algorithm's preset, and applies explicit overrides last. Two algorithms:

- `paper`: Algorithm 1 verbatim. Reward RSS_t - RSS_{t-1}, the mission's gamma, Q initialised
  to 0, a blocked move replaced by a random other action (the blocked action is never updated),
  no bootstrap at the step limit.
- `default`: the same tabular Q-learning and the same RSS-difference term, plus what the
  measurements in docs/reproduce/ showed it needs to find the victim by the shortest way:
  the RSS of a cell as its best-heading reading (a function of the state, so the reward is
  Markov), gamma = 1 (so the RSS term telescopes and cannot hold the drone at a local maximum),
  alpha = 1 (the training world is deterministic, so one sample is the expectation), a cost
  per metre flown and a found bonus (so the shortest path is the optimum), a penalty learned on
  the attempted wall move (so the greedy policy never asks for a wall), and bootstrapping at
  the step limit (a time limit is not a property of the state).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
from dataclasses import dataclass
from typing import Any

from rf_world.mission import Mission

__all__ = ["ALGORITHMS", "TrainConfig", "field_docs"]

# Option values per algorithm; None means "the mission's value".
ALGORITHMS: dict[str, dict[str, Any]] = {
    "paper": {"alpha": None, "gamma": None, "found_bonus": 0.0, "step_cost_per_m": 0.0,
              "wall_penalty": 0.0, "learn_blocked": False, "bootstrap_timeout": False,
              "q_init": 0.0, "reading": "flown_heading"},
    "default": {"alpha": 1.0, "gamma": 1.0, "found_bonus": 100.0, "step_cost_per_m": 2.0,
                "wall_penalty": 10.0, "learn_blocked": True, "bootstrap_timeout": True,
                "q_init": 0.0, "reading": "best_heading"},
}


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters and options of one training run (all resolved, no unknowns)."""

    episodes: int = 30000
    """number of training episodes"""
    seed: int = 0
    """seed of the training random stream (SplitMix64); the same seed gives the same Q-table"""
    starts: str = "mission"
    """where episodes start: `mission` (uav.start, as the paper) or `random` (any free cell
    from which the victim can be reached, so the policy knows the way from anywhere)"""
    algorithm: str = "default"
    """`paper` (Algorithm 1 verbatim) or `default` (paper + the options below as measured)"""
    alpha: float = 0.1
    """learning rate of the update Q <- (1-alpha) Q + alpha [r + gamma max Q'] (paper: the
    mission's; default: 1, exact in a deterministic world)"""
    gamma: float = 1.0
    """discount factor (paper: the mission's; default: 1, so the RSS term telescopes)"""
    epsilon_start: float = 1.0
    """exploration rate of the first episode"""
    epsilon_end: float = 0.05
    """exploration rate from `epsilon_decay_episodes` on"""
    epsilon_decay_episodes: int = 20000
    """episodes over which epsilon falls linearly from start to end (0: always the end)"""
    max_steps: int = 500
    """step limit of an episode (search.max_steps)"""
    found_bonus: float = 0.0
    """reward (dB) added on the step that finds the victim"""
    step_cost_per_m: float = 0.0
    """reward (dB) subtracted per metre flown (a diagonal step costs sqrt(2) x spacing)"""
    wall_penalty: float = 0.0
    """reward (dB) of an attempted move into a wall, learned on that action when
    `learn_blocked`; the drone stays put and the paper's random replacement follows"""
    learn_blocked: bool = False
    """update Q of the attempted blocked action (paper: never updated, stays at q_init)"""
    bootstrap_timeout: bool = False
    """bootstrap on the last step of an episode cut by the step limit (paper: terminal)"""
    q_init: float = 0.0
    """initial value of every Q entry (above the true values: optimistic exploration)"""
    reading: str = "flown_heading"
    """the RSS of the reward's difference term: `flown_heading` (what a directional receiver
    reads after flying action a into cell c, rss[a, c]: the paper as specified) or
    `best_heading` (the cell's RSS label, max over headings: a function of the state, so the
    term is a potential and, with gamma = 1, cannot change which path is best). The found
    test is always the reading at the flown heading, as in flight."""
    encoder: str = "cell"
    """state encoder (`cell`: one state per grid cell)"""

    def __post_init__(self) -> None:
        problems = []
        if self.episodes <= 0:
            problems.append(f"episodes must be > 0, got {self.episodes}")
        if self.starts not in ("mission", "random"):
            problems.append(f"starts must be mission or random, got {self.starts!r}")
        if self.algorithm not in ALGORITHMS:
            problems.append(f"algorithm must be one of {sorted(ALGORITHMS)}, "
                            f"got {self.algorithm!r}")
        if not 0 < self.alpha <= 1:
            problems.append(f"alpha must be in (0, 1], got {self.alpha}")
        if not 0 <= self.gamma <= 1:
            problems.append(f"gamma must be in [0, 1], got {self.gamma}")
        for name in ("epsilon_start", "epsilon_end"):
            if not 0 <= getattr(self, name) <= 1:
                problems.append(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.epsilon_decay_episodes < 0 or self.max_steps <= 0:
            problems.append("epsilon_decay_episodes must be >= 0 and max_steps > 0")
        if self.reading not in ("flown_heading", "best_heading"):
            problems.append(f"reading must be flown_heading or best_heading, "
                            f"got {self.reading!r}")
        if self.encoder != "cell":
            problems.append(f"encoder {self.encoder!r} is not implemented (known: cell)")
        if problems:
            raise ValueError("; ".join(problems))

    @classmethod
    def from_mission(cls, mission: Mission, **overrides: Any) -> TrainConfig:
        """Mission defaults, then the algorithm's preset, then `overrides` (None = not given)."""
        overrides = {k: v for k, v in overrides.items() if v is not None}
        unknown = set(overrides) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"unknown training options: {sorted(unknown)}")
        t = mission.training
        values: dict[str, Any] = {
            "episodes": t.episodes, "seed": t.seed, "starts": t.starts,
            "algorithm": t.algorithm, "alpha": t.alpha, "gamma": t.gamma,
            "epsilon_start": t.epsilon.start, "epsilon_end": t.epsilon.end,
            "epsilon_decay_episodes": t.epsilon.decay_episodes,
            "max_steps": mission.search.max_steps, "encoder": t.encoder,
        }
        algorithm = overrides.get("algorithm", values["algorithm"])
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {sorted(ALGORITHMS)}, "
                             f"got {algorithm!r}")
        for key, value in ALGORITHMS[algorithm].items():
            if value is not None:
                values[key] = value
        values.update(overrides)
        return cls(**values)

    def hyper(self) -> dict[str, Any]:
        """Every field as plain JSON values (what the policy meta records)."""
        return dataclasses.asdict(self)


def field_docs(cls: type) -> dict[str, str]:
    """The docstring written under each field of a dataclass, joined onto one line."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs
