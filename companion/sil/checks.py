"""What `companion sil` checks before it starts any process: bad input is exit 2, at once.

Each check returns the problem (naming the flag) or None; `problems` runs them all. Only what
is cheap is checked here (no plan model, no training): a searcher's own settings are checked by
`companion fly` as it starts.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
from pathlib import Path
from typing import Any

from sar_common.sim import speed_problem

__all__ = ["cell_policy_victim_problem", "problems", "searcher_problem"]


def searcher_problem(kind: str | None) -> str | None:
    """`--searcher`: a known kind, or MODULE:FUNCTION whose module can be found."""
    if kind is None:
        return None
    from companion.search.kinds import SEARCHER_KINDS

    if ":" in kind:
        module, _, func = kind.partition(":")
        try:
            found = module and func and importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        return None if found else f"--searcher {kind}: no module {module!r} to import"
    if kind not in SEARCHER_KINDS:
        return (f"--searcher: unknown searcher {kind!r} (known: {', '.join(SEARCHER_KINDS)}, "
                "or MODULE:FUNCTION)")
    return None


def cell_policy_victim_problem(policy: str | None, victim_xy: tuple[float, float] | None,
                               radius_m: float) -> str | None:
    """A cell policy knows the way to one victim: refuse it for a `--victim` elsewhere."""
    if policy is None or victim_xy is None:
        return None
    from companion.flight.flyer import policy_victims

    if policy_victims(policy) == "random":
        return None
    try:
        import numpy as np

        with np.load(policy, allow_pickle=False) as npz:
            meta = json.loads(str(npz["meta"]))
        trained = meta["mission"]["summary"]["victim_position"]
    except Exception:  # noqa: BLE001 - an unreadable policy is load_policy's to name
        return None
    if trained is None:
        return None
    gap = math.dist(victim_xy, (float(trained[0]), float(trained[1])))
    if gap <= radius_m:
        return None
    return (f"--policy {policy} is a cell policy trained for the victim at ({trained[0]:g}, "
            f"{trained[1]:g}); --victim {victim_xy[0]:g},{victim_xy[1]:g} is {gap:.1f} m from "
            "it, and a cell policy knows the way to its own victim only. Fly a policy trained "
            "with --victims random, or --searcher descent")


def policy_victims_of(policy: str) -> str:
    """`random` or `mission`: what the policy file was trained for (`flyer.policy_victims`)."""
    from companion.flight.flyer import policy_victims

    return policy_victims(policy)


def problems(args: argparse.Namespace, truth: Any) -> list[str]:
    """Every problem of sil's flags found without starting anything (`truth`: the mission with
    the victim that rf-world will serve)."""
    out = []
    speed = speed_problem(args.speed)
    if speed is not None:
        out.append(f"--speed {args.speed:g}: {speed}")
    if not (math.isfinite(args.timeout_s) and args.timeout_s > 0):
        out.append(f"--timeout-s {args.timeout_s:g}: must be > 0")
    drift = getattr(args, "odometry_drift", 0.0)
    if not (math.isfinite(drift) and 0 <= drift <= 100):
        out.append(f"--odometry-drift {drift:g}: must be a percentage in [0, 100]")
    battery = getattr(args, "battery_s", None)
    if battery is not None and not (math.isfinite(battery) and battery > 0):
        out.append(f"--battery-s {battery:g}: must be > 0 sim seconds")
    if battery is not None and getattr(args, "ardupilot_sitl", None) is not None:
        out.append("--battery-s with --ardupilot-sitl: the SITL's battery is its own "
                   "(set its BATT_* parameters)")
    searcher = searcher_problem(args.searcher)
    if searcher is not None:
        out.append(searcher)
    if args.policy is not None and not Path(args.policy).is_file():
        out.append(f"--policy {args.policy}: no such file")
    elif args.searcher is None and len(truth.victims) > 1 and args.policy is not None and \
            policy_victims_of(args.policy) != "random":
        out.append(f"--policy {args.policy} is a cell policy: it knows the way to one victim, "
                   f"and {len(truth.victims)} are served. Fly a policy trained with --victims "
                   "random, or --searcher descent")
    elif args.searcher is None and args.victim:
        victim = cell_policy_victim_problem(args.policy, truth.victim.position,
                                            truth.search.found_radius_m)
        if victim is not None:
            out.append(victim)
    return out
