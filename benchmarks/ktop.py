"""Benchmark: the default global KTOP solve (simthrow.optimize.solvers.solve) on each study arm.

    python benchmarks/ktop.py [--accels LIST] [--jerk J] [--seeds N] [--local sqp|slsqp|both] [--json]

For each arm and acceleration limit [rad/s^2] (default 1 and 0.5, jerk 20 [rad/s^3] as in the
README's validate example), the solve runs once per seed (default 5 seeds), timed in this process
(one core) after a warm-up that loads the compiled kernels; prints the median time per solve [ms]
and the distances' relative spread over the seeds (0 when every seed finds the same optimum). The
JSON carries the machine and its load before and after.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from tqdm import tqdm

from simthrow.model.arm import Arm
from simthrow.optimize.solve import problem_for
from simthrow.optimize.solvers import solve

from _machine import load, stamp


def bench(arm_name: str, accel: float, jerk, seeds: int, local: str) -> dict:
    prob = problem_for(Arm.builtin(arm_name), "ktop", accel=accel, jerk=jerk)
    solve(prob, seed=0, local=local)  # warm-up
    times, dist = [], []
    for s in tqdm(range(seeds), desc=f"{arm_name} a={accel:g} {local}", leave=False, file=sys.stderr):
        t0 = time.perf_counter()
        r = solve(prob, seed=s, local=local)
        times.append(time.perf_counter() - t0)
        dist.append(float(prob.distance(r.x)[0]))
    dist = np.array(dist)
    return {"arm": arm_name, "accel": accel, "jerk": jerk, "local": local, "seeds": seeds,
            "distance": float(dist.max()), "spread_rel": float((dist.max() - dist.min()) / dist.max()),
            "median_ms": float(1e3 * np.median(times)), "mean_ms": float(1e3 * np.mean(times))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accels", default="1,0.5")
    ap.add_argument("--jerk", type=float, default=20.0, help="jerk limit (0: none)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--local", choices=("sqp", "slsqp", "both"), default="both")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        accels = [float(a) for a in args.accels.split(",")]
    except ValueError:
        print(f"ktop.py: error: --accels takes comma-separated numbers, got {args.accels!r}", file=sys.stderr)
        return 2
    if args.seeds < 1 or any(a <= 0 for a in accels):
        print("ktop.py: error: --seeds must be >= 1 and accelerations > 0", file=sys.stderr)
        return 2
    jerk = args.jerk if args.jerk > 0 else None
    locals_ = ("sqp", "slsqp") if args.local == "both" else (args.local,)
    load_before = load()
    rows = [bench(arm, a, jerk, args.seeds, loc) for arm in ("rr", "rrr", "6r") for a in accels for loc in locals_]
    load_after = load()
    if args.json:
        print(json.dumps({**stamp(load_before), "rows": rows}, indent=2))
        return 0
    print(f"{'arm':5} {'accel':>6} {'local':6} {'distance [m]':>12} {'spread':>9} {'median ms':>9} {'mean ms':>8}")
    for r in rows:
        print(f"{r['arm']:5} {r['accel']:6g} {r['local']:6} {r['distance']:12.6f} {r['spread_rel']:9.1e} "
              f"{r['median_ms']:9.2f} {r['mean_ms']:8.2f}")
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
