"""State encoders: observation -> state index. Pluggable by name (`register_encoder`).

`cell`, the paper's one-state-per-grid-cell, maps a position to its cell; encoders that need no
map position can be registered later without changing the file format. A policy's meta names
its encoder.

The policy state is not the navigation cell: the drone always moves between grid cells (the move
table, `companion.world.transition`), while the Q-table is indexed by the encoder's state, in
[0, n_states). An encoder may keep a history over a search: `reset()` at the start of one,
then `update(obs)` at every arrival returns the state (for a memoryless encoder, `encode(obs)`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from companion.policy.errors import PolicyError
from companion.policy.grid import GridMeta, Observation

if TYPE_CHECKING:
    from companion.policy.meta import PolicyMeta

__all__ = ["CellEncoder", "EncoderFactory", "StateEncoder", "encoder_names", "make_encoder",
           "register_encoder"]


class StateEncoder(Protocol):
    """Maps an observation to a state index in [0, n_states)."""

    @property
    def name(self) -> str: ...

    @property
    def n_states(self) -> int: ...

    def encode(self, obs: Observation) -> int:
        """The state of `obs` given the history so far (not recorded: see `update`)."""
        ...

    def reset(self) -> None:
        """Forget the history: a new search starts."""
        ...

    def update(self, obs: Observation) -> int:
        """Record `obs` (the drone arrived, or a wall stopped it) and return the new state."""
        ...


@dataclass(frozen=True)
class CellEncoder:
    """The paper's state: one state per grid cell (its "unique RSS label" amounts to this)."""

    grid: GridMeta
    name: str = "cell"

    @property
    def n_states(self) -> int:
        return self.grid.n_states

    def encode(self, obs: Observation) -> int:
        return self.encode_plan(*self.grid.plan_of_ned(obs.north_m, obs.east_m))

    def encode_plan(self, x: float, y: float) -> int:
        """State of a plan-frame point (metres)."""
        return self.grid.state(*self.grid.cell_of_plan(x, y))

    def reset(self) -> None:
        """No history: nothing to forget."""

    def update(self, obs: Observation) -> int:
        return self.encode(obs)

    def cell_states(self) -> NDArray[np.int64]:
        """[n_cells] the state of every navigation cell (for the training kernel): itself."""
        return np.arange(self.grid.n_states, dtype=np.int64)


EncoderFactory = Callable[["PolicyMeta"], StateEncoder]
_ENCODERS: dict[str, EncoderFactory] = {"cell": lambda meta: CellEncoder(meta.grid)}


def register_encoder(name: str, factory: EncoderFactory) -> None:
    """Make a state encoder available by name (for policies whose meta names it)."""
    if not name or name in _ENCODERS:
        raise ValueError(f"encoder name {name!r} is empty or already registered")
    _ENCODERS[name] = factory


def encoder_names() -> tuple[str, ...]:
    return tuple(sorted(_ENCODERS))


def make_encoder(meta: PolicyMeta) -> StateEncoder:
    try:
        factory = _ENCODERS[meta.encoder]
    except KeyError:
        raise PolicyError("<policy>", f"unknown state encoder {meta.encoder!r} "
                                      f"(known: {', '.join(encoder_names())})") from None
    return factory(meta)
