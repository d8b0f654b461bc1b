"""Benchmark: the frame model (`rf_world.frames`) for K phones on one channel.

    .venv/bin/python bench/bench_frames.py [--phones 1 2 3 5 10] [--seconds 600] [--repeats 5]

For K phones at equal received power and the default idle-phone traffic (2 frames/s of
1.3 ms), prints the share of frames lost to collisions over `--seconds` of sim time in 50 ms
steps (the pose rate of DESIGN 5) beside unslotted ALOHA's 1 - exp(-2 G), and the median wall
time of one step (`advance`), which `rf-world serve` runs once per pose.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from rf_world.frames import AirParams, Phone, advance, start_air
from rf_world.mission import DEFAULT_TRAFFIC

STEP_S = 0.05


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phones", type=int, nargs="+", default=[1, 2, 3, 5, 10])
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rate, airtime = DEFAULT_TRAFFIC.frames_per_s, DEFAULT_TRAFFIC.airtime_s
    params = AirParams(noise_dbm=-105.0)
    print(f"traffic {rate:g} frames/s x {airtime * 1e3:g} ms, steps {STEP_S * 1e3:g} ms, "
          f"{args.seconds:g} s of sim time, equal powers, one channel")
    print("phones  sent   lost_rate  aloha_1-exp(-2G)  step_us_median")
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
        print(f"{k:6d}  {sent:5d}  {lost / max(sent, 1):9.4f}  {1 - math.exp(-2 * g):16.4f}  "
              f"{step_s * 1e6:14.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
