"""`companion train MISSION_OR_DIR --victims random --out g.npz`: a policy for any victim.

MISSION_OR_DIR is one mission file or a directory of them (a corpus of buildings, e.g. from
`rf-world generate`); one table is trained over all of them, a victim drawn per episode.
`--episodes`, `--seed` and `--encoder` (belief, reactive) apply; other training flags belong to
the paper's setting (`--victims mission`) and are refused here.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from companion.search.features import ENCODERS

__all__ = ["run_random_victims"]

_ALLOWED = {"episodes", "seed", "encoder"}


def _missions(path: Path) -> list:
    from rf_world.mission import load_mission

    if path.is_dir():
        files = sorted(path.glob("*.yaml"))
        if not files:
            raise ValueError(f"{path}: no *.yaml mission files in this directory")
        return [load_mission(f) for f in files]
    return [load_mission(path)]


def run_random_victims(args: argparse.Namespace) -> int:
    from companion.search.training import (
        RandomVictimsConfig,
        save_random_policy,
        train_random_victims,
    )
    from rf_world.errors import RfWorldError

    given = {k[4:]: v for k, v in vars(args).items() if k.startswith("cfg_") and v is not None}
    extra = sorted(set(given) - _ALLOWED)
    if extra:
        flags = ", ".join("--" + k.replace("_", "-") for k in extra)
        print(f"companion train: {flags} apply to --victims mission only", file=sys.stderr)
        return 2
    encoder = given.get("encoder", "descent")
    if encoder not in ENCODERS:
        print(f"companion train: --encoder with --victims random is one of "
              f"{', '.join(ENCODERS)}, got {encoder!r}", file=sys.stderr)
        return 2
    try:
        missions = _missions(Path(args.mission))
        config = RandomVictimsConfig(episodes=given.get("episodes", 6000),
                                     seed=given.get("seed", 0), encoder=encoder)
        policy = train_random_victims(missions, config, progress=not args.no_progress)
    except (RfWorldError, ValueError, OSError) as exc:
        print(f"companion train: {exc}", file=sys.stderr)
        return 2
    out = save_random_policy(policy, args.out)
    curve = Path(args.curve) if args.curve else out.with_suffix(".curve.png")
    _plot_curve(policy.outcomes, curve)
    m = policy.meta
    print(json.dumps({"policy": str(out), "curve": str(curve), "missions": len(missions),
                      "episodes": m["episodes"], "encoder": m["encoder"],
                      "training_wall_s": m["training_wall_s"],
                      "final_found_rate": m["final_found_rate"],
                      "final_false_rate": m["final_false_rate"]}))
    return 0


def _plot_curve(outcomes, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    w = max(1, min(200, len(outcomes) // 10))
    kernel = np.ones(w) / w
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(np.convolve(outcomes == 1, kernel, mode="valid"), label="found")
    ax.plot(np.convolve(outcomes == -1, kernel, mode="valid"), label="false find")
    ax.set_xlabel("episode")
    ax.set_ylabel(f"rate (moving mean of {w})")
    ax.set_ylim(0, 1)
    ax.legend()
    ax.set_title("training over random victims")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
