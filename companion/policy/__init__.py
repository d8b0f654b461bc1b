"""Q-policies on disk (`q.npz`, docs/DESIGN.md section 8) and the pure decision step.

A policy file is a NumPy archive with exactly two members:

- `q`: float32 `[n_states, 8]`, the Q-table (action order N, NE, E, SE, S, SW, W, NW);
- `meta`: a 0-d unicode array holding one JSON object: format name and version, state encoder,
  grid (origin, spacing, shape, take-off point), action table (names, headings, grid steps),
  mission name, sha256 and a short summary, receiver antenna, frequency, found threshold,
  algorithm and hyper-parameters, episodes, seed, training wall time.

This package must not import `rf_world`: the flight code (`companion fly`) loads policies on a
real vehicle and gets everything it needs (grid, action table, encoder) from the meta. Loading
validates everything and raises `PolicyError` naming the file and what is wrong; a caller that
knows which mission it flies passes a `PolicyExpectation` and a policy trained for another
mission, grid or encoder is refused with a message listing every difference.

Decisions are pure: `Policy.act(state)` is the greedy action (ties go to the lowest action
index, so a decision is reproducible), and `Policy.decide(observation)` encodes the observation
with the policy's state encoder first. Encoders are pluggable (`register_encoder`): `cell`, the
paper's one-state-per-grid-cell, maps a position to its cell; encoders that need no map position
can be registered later without changing the file format.

Modules: `errors` (PolicyError), `grid` (GridMeta, Observation), `encoders`, `meta` (PolicyMeta,
PolicyExpectation), `qtable` (Policy, save_policy, load_policy). The action table is
`sar_common.actions`.
"""

from companion.policy.encoders import (
    CellEncoder,
    StateEncoder,
    encoder_names,
    make_encoder,
    register_encoder,
)
from companion.policy.errors import PolicyError
from companion.policy.grid import GridMeta, Observation
from companion.policy.meta import FORMAT_NAME, FORMAT_VERSION, PolicyExpectation, PolicyMeta
from companion.policy.qtable import Policy, load_policy, save_policy

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CellEncoder",
    "GridMeta",
    "Observation",
    "Policy",
    "PolicyError",
    "PolicyExpectation",
    "PolicyMeta",
    "StateEncoder",
    "encoder_names",
    "load_policy",
    "make_encoder",
    "register_encoder",
    "save_policy",
]
