"""Benchmark: the frame model (`rf_world.frames`) for K phones on one channel.

    .venv/bin/python bench/bench_frames.py [--phones 1 2 3 5 10] [--seconds 600] [--repeats 5]
        [--plot docs/frames/loss.png]

For K phones at equal received power and the default idle-phone traffic (2 frames/s of
1.3 ms), prints the share of frames lost to collisions over `--seconds` of sim time in 50 ms
steps (the pose rate of DESIGN 5) beside unslotted ALOHA's 1 - exp(-2 G), and the median wall
time of one step (`advance`), which `rf-world serve` runs once per pose. Then the median
compute time of one pose in `rf-world serve`'s receiver on `--mission` (floorplan2) with one
unnamed victim (today's reading per pose) and with three phones (frames, one sample per id).
"""

from __future__ import annotations

import argparse
import logging
import math
import statistics
import time
from pathlib import Path

import numpy as np

from rf_world.frames import AirParams, Phone, advance, start_air
from rf_world.mission import DEFAULT_TRAFFIC, load_mission
from rf_world.serve import Receiver, with_victim_flags
from sar_common.zenoh import Pose

REPO = Path(__file__).resolve().parents[1]

STEP_S = 0.05


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phones", type=int, nargs="+", default=[1, 2, 3, 5, 10])
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--mission", type=Path, default=REPO / "missions" / "floorplan2.yaml")
    parser.add_argument("--plot", type=Path, default=None,
                        help="PNG of the loss against the number of phones, beside ALOHA's")
    args = parser.parse_args()
    rate, airtime = DEFAULT_TRAFFIC.frames_per_s, DEFAULT_TRAFFIC.airtime_s
    params = AirParams(noise_dbm=-105.0)
    print(f"traffic {rate:g} frames/s x {airtime * 1e3:g} ms, steps {STEP_S * 1e3:g} ms, "
          f"{args.seconds:g} s of sim time, equal powers, one channel")
    print("phones  sent   lost_rate  aloha_1-exp(-2G)  step_us_median")
    rows: list[tuple[int, float, float]] = []
    for k in args.phones:
        phones = [Phone(f"phone-{i + 1}", 2.4e9, rate, airtime) for i in range(k)]
        walls = []
        for r in range(args.repeats):
            rng = np.random.default_rng(r)
            state = start_air(phones, 0.0, rng)
            sent = lost = 0
            times = []
            for n in range(1, int(args.seconds / STEP_S) + 1):
                t0 = time.perf_counter()
                state, step = advance(state, phones, n * STEP_S, [-60.0] * k, rng, params)
                times.append(time.perf_counter() - t0)
                sent += int(step.sent.sum())
                lost += int(step.collided.sum())
            walls.append((statistics.median(times), sent, lost))
        step_s = statistics.median(w[0] for w in walls)
        sent = sum(w[1] for w in walls)
        lost = sum(w[2] for w in walls)
        g = (k - 1) * rate * airtime
        rows.append((k, lost / max(sent, 1), 1 - math.exp(-2 * g)))
        print(f"{k:6d}  {sent:5d}  {lost / max(sent, 1):9.4f}  {1 - math.exp(-2 * g):16.4f}  "
              f"{step_s * 1e6:14.0f}")
    if args.plot is not None:
        plot(rows, args.plot, f"{rate:g} frames/s x {airtime * 1e3:g} ms per phone, equal "
                              f"powers, one channel, {args.seconds:g} s x {args.repeats}")
    serve_poses(args.mission)
    return 0


def plot(rows: list[tuple[int, float, float]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = [r[0] for r in rows]
    fig, ax = plt.subplots(figsize=(5.5, 3.6), dpi=100)
    ax.plot(k, [100 * r[2] for r in rows], "-", color="grey", label="ALOHA 1 - exp(-2G)")
    ax.plot(k, [100 * r[1] for r in rows], "o", color="tab:red", label="rf_world.frames")
    ax.set_xlabel("phones on the channel")
    ax.set_ylabel("frames lost to collisions (%)")
    ax.set_title(title, fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    print(path)


class _Discard:
    def put(self, payload: bytes) -> None:
        pass


def serve_poses(mission_path: Path, poses: int = 400) -> None:
    """Median compute per pose of the receiver (no Zenoh: payloads discarded)."""
    print(f"rf-world serve, {mission_path.name}: victims  median_ms_per_pose")
    for flags in (["55,38"], ["a@55,38", "b@10,30", "c@30,10"]):
        mission = with_victim_flags(load_mission(mission_path), flags)
        rx = Receiver(mission, None, rng=np.random.default_rng(0),
                      logger=logging.getLogger("bench"))
        rx.warm_up()
        rx._pub = _Discard()
        for k in range(1, poses + 1):
            rx._publish(Pose(t=k * 0.05, seq=k, x=5 + 0.1 * k, y=5 + 0.05 * k, z=1.5,
                             heading_deg=3.0 * k))
        print(f"{len(flags):>38d}  {1e3 * statistics.median(rx.stats.compute_s):17.2f}")


if __name__ == "__main__":
    raise SystemExit(main())
