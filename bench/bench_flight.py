"""Benchmark of the flight: control latency and the wall time of a whole SIL flight.

    .venv/bin/python bench/bench_flight.py [--mission missions/floorplan1.yaml] [--speed 20]
                                           [--runs 1] [--pairs mavsdk:px4,pymavlink:ardupilot]

For each (backend, personality) pair it runs `companion sil MISSION --speed K` (the real stack:
mosquitto, rf-world serve, fake-autopilot, companion fly, each a process) and reports:

- control latency: from the arrival of the RSS sample a decision uses (stamped in the Zenoh
  callback) to the moment the next position setpoint left the companion's UDP socket (stamped
  at sendto; for MAVSDK, on the first frame of its stream carrying the new target), per step,
  median and 99th percentile over every step of every run;
- flight wall time: the whole `companion sil` command, from start to exit (training excluded:
  the policy is trained, and cached, before the clock starts), and the search alone.

Targets (issue #5): latency median < 5 ms; floorplan1 SIL flight at --speed 20 < 30 s.
Exit status 0 when every target is met, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
LATENCY_TARGET_MS = 5.0
FLIGHT_TARGET_S = 30.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default=str(REPO / "missions" / "floorplan1.yaml"))
    ap.add_argument("--speed", type=float, default=20.0)
    ap.add_argument("--runs", type=int, default=1, help="flights per pair")
    ap.add_argument("--pairs", default="mavsdk:px4,pymavlink:ardupilot",
                    help="backend:personality, comma separated")
    args = ap.parse_args(argv)

    from companion.sil import policy_for
    from rf_world.mission import load_mission

    mission = load_mission(args.mission)
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "uav-rf-sar"
    policy = policy_for(mission, None, cache)
    companion = str(Path(sys.executable).parent / "companion")
    rows = []
    pooled: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bench-flight-") as tmp:
        for pair in args.pairs.split(","):
            backend, personality = pair.split(":")
            for run in range(args.runs):
                out = Path(tmp) / f"{backend}-{personality}-{run}"
                summary = out / "sil.json"
                t0 = time.perf_counter()
                res = subprocess.run([companion, "sil", args.mission, "--policy", str(policy),
                                      "--speed", f"{args.speed:g}", "--backend", backend,
                                      "--personality", personality, "--out", str(out),
                                      "--json", str(summary)],
                                     capture_output=True, text=True, cwd=REPO)
                wall = time.perf_counter() - t0
                if res.returncode != 0 or not summary.exists():
                    print(res.stdout[-3000:], res.stderr[-3000:], sep="\n")
                    print(f"bench: {pair} run {run} failed (exit {res.returncode})")
                    return 1
                figures = json.loads(summary.read_text())
                start = figures["per_start"][0]
                lat = _latencies(Path(figures["run_dir"]))
                pooled += lat
                rows.append((pair, run, start["outcome"], start["steps"], start["wall_s"],
                             wall, float(np.median(lat)), float(np.percentile(lat, 99)), len(lat)))
    print(f"bench_flight: {mission.name}, --speed {args.speed:g}, {args.runs} run(s) per pair")
    print(f"{'pair':<22} {'run':>3} {'outcome':>8} {'steps':>5} {'search s':>9} "
          f"{'sil wall s':>10} {'lat med ms':>10} {'lat p99 ms':>10} {'n':>4}")
    for pair, run, outcome, steps, search, wall, med, p99, n in rows:
        print(f"{pair:<22} {run:>3} {outcome:>8} {steps:>5} {search:>9.2f} {wall:>10.2f} "
              f"{med:>10.3f} {p99:>10.3f} {n:>4}")
    pooled_med, pooled_p99 = float(np.median(pooled)), float(np.percentile(pooled, 99))
    worst = max(r[5] for r in rows)
    ok_lat, ok_wall = pooled_med < LATENCY_TARGET_MS, worst < FLIGHT_TARGET_S
    print(f"control latency (RSS sample in -> setpoint on the wire), all steps: median "
          f"{pooled_med:.3f} ms, p99 {pooled_p99:.3f} ms, n={len(pooled)}  "
          f"[target median < {LATENCY_TARGET_MS:g} ms: {'met' if ok_lat else 'MISSED'}]")
    print(f"whole SIL flight wall time: worst {worst:.2f} s  "
          f"[target < {FLIGHT_TARGET_S:g} s: {'met' if ok_wall else 'MISSED'}]")
    return 0 if ok_lat and ok_wall else 1


def _latencies(run_dir: Path) -> list[float]:
    out = []
    for log in run_dir.glob("*/flight.jsonl"):
        for line in log.read_text().splitlines():
            rec = json.loads(line)
            if rec.get("kind") == "step" and rec.get("latency_ms") is not None:
                out.append(float(rec["latency_ms"]))
    return out


if __name__ == "__main__":
    raise SystemExit(main())
