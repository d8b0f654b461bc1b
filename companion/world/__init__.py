"""The search world's step rules, written once (`transition`).

Training's JIT kernel, the textbook reference loop, the evaluation's simulated flights, the
flight's decision step and the Gymnasium environment all move, read and test "found" through
`companion.world.transition`. This package imports nothing of `rf_world`: the flight path uses
it on a real vehicle.
"""

from companion.world.transition import (
    ALL_ACTIONS,
    action_count,
    allowed_actions,
    is_found,
    move,
    nth_action,
    on_grid_actions,
    reading,
    replacement,
    step_length_m,
)

__all__ = ["ALL_ACTIONS", "action_count", "allowed_actions", "is_found", "move", "nth_action",
           "on_grid_actions", "reading", "replacement", "step_length_m"]
