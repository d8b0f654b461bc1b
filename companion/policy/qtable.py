"""The policy itself (a Q-table with its meta, `act` the pure greedy step) and `q.npz` on disk.

A policy file is a NumPy archive with exactly two members, `q` (float32 `[n_states, 8]`) and
`meta` (a 0-d unicode array holding the JSON of `PolicyMeta`). Saving is atomic; loading
validates everything and raises `PolicyError` naming the file and what is wrong.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.policy.encoders import StateEncoder, encoder_names, make_encoder
from companion.policy.errors import PolicyError
from companion.policy.grid import GridMeta, Observation
from companion.policy.meta import PolicyExpectation, PolicyMeta
from sar_common.actions import N_ACTIONS

__all__ = ["Policy", "load_policy", "save_policy"]


@dataclass(frozen=True, eq=False)
class Policy:
    """A Q-table with its meta; `act` is the pure greedy decision step."""

    q: NDArray[np.float32]
    meta: PolicyMeta

    def __post_init__(self) -> None:
        _check_table(self.q, self.meta, "<policy>")

    @cached_property
    def encoder(self) -> StateEncoder:
        return make_encoder(self.meta)

    @property
    def grid(self) -> GridMeta:
        return self.meta.grid

    def act(self, state: int, exclude: Iterable[int] = ()) -> int:
        """Greedy action at `state`; ties go to the lowest index.

        `exclude` lists actions known not to work here (e.g. a move the autopilot just refused
        at a wall): they are skipped, so a drone that bumps a wall does not ask for it again.
        Raises `PolicyError` for a state outside the table or when every action is excluded.
        """
        if not 0 <= state < self.q.shape[0]:
            raise PolicyError("<policy>", f"state {state} outside the table "
                                          f"(0..{self.q.shape[0] - 1})")
        row = self.q[state].astype(np.float64)
        for a in exclude:
            row[int(a)] = -np.inf
        if not np.isfinite(row).any():
            raise PolicyError("<policy>", f"every action is excluded at state {state}")
        return int(np.argmax(row))

    def decide(self, obs: Observation, exclude: Iterable[int] = ()) -> int:
        """Encode the observation, then `act`."""
        return self.act(self.encoder.encode(obs), exclude)

    def greedy_actions(self) -> NDArray[np.int64]:
        """[n_states] greedy action of every state (same tie rule as `act`)."""
        return np.argmax(self.q, axis=1).astype(np.int64)

    def check(self, expect: PolicyExpectation, source: str = "<policy>") -> None:
        """Refuse (`PolicyError`) a policy trained for another mission, grid or encoder."""
        diffs = expect.differences(self.meta)
        if diffs:
            raise PolicyError(source, "policy was trained for something else", diffs)


def _check_table(q: Any, meta: PolicyMeta, source: str) -> None:
    if not isinstance(q, np.ndarray) or q.dtype != np.float32 or q.ndim != 2:
        raise PolicyError(source, f"q: expected a float32 [n_states, {N_ACTIONS}] array, got "
                                  f"{getattr(q, 'dtype', type(q).__name__)} "
                                  f"{getattr(q, 'shape', '')}")
    want = (meta.grid.n_states, N_ACTIONS)
    if q.shape != want:
        raise PolicyError(source, f"q: shape {q.shape} does not match the grid "
                                  f"({meta.grid.ny} x {meta.grid.nx} cells, {N_ACTIONS} actions)")
    if not np.isfinite(q).all():
        raise PolicyError(source, "q: holds NaN or infinite values")


def save_policy(path: str | Path, policy: Policy) -> Path:
    """Write `policy` to `path` (a .npz), atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, q=np.ascontiguousarray(policy.q, dtype=np.float32),
                            meta=np.array(policy.meta.to_json()))
    os.replace(tmp, path)
    return path


def load_policy(path: str | Path, expect: PolicyExpectation | None = None) -> Policy:
    """Read and validate a policy file; with `expect`, refuse one trained for something else."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise PolicyError(source, "no such policy file")
    if not zipfile.is_zipfile(path):
        raise PolicyError(source, "not a .npz archive (damaged, or not a policy file)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            members = set(npz.files)
            if members != {"q", "meta"}:
                raise PolicyError(source, f"not a Q-policy archive: members {sorted(members)}, "
                                          "expected ['meta', 'q']")
            q = npz["q"]
            meta_arr = npz["meta"]
    except PolicyError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise PolicyError(source, f"not a readable .npz archive ({exc})") from exc
    if meta_arr.shape != () or meta_arr.dtype.kind != "U":
        raise PolicyError(source, "meta: expected a JSON string")
    meta = PolicyMeta.from_json(str(meta_arr), source)
    if meta.encoder not in encoder_names():
        raise PolicyError(source, f"meta.encoder: unknown state encoder {meta.encoder!r} "
                                  f"(known: {', '.join(encoder_names())})")
    _check_table(q, meta, source)
    policy = Policy(q=q, meta=meta)
    if expect is not None:
        policy.check(expect, source)
    return policy
