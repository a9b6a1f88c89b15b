"""Benchmark: planning a 6-joint throw trajectory with Ruckig, sampling it, and checking its limits.

    python benchmarks/trajectory.py [--samples N] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from simthrow.model.limits import Limits
from simthrow.trajectory.throw import plan_throw

from _machine import load, load_line, with_machine


def fastest(fn, repeats: int = 5) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    n = 6
    lim = Limits(q_min=np.full(n, -2.618), q_max=np.full(n, 2.618), velocity=math.pi, accel=10.0, jerk=100.0)
    q = np.zeros(n)
    qd = math.pi * np.array([1, -1, 0.5, 0.3, -0.7, 1])
    tr = plan_throw(q, qd, lim)
    ts = np.linspace(0.0, tr.duration, args.samples)
    out = {"joints": n, "samples": args.samples,
           "plan_ms": 1e3 * fastest(lambda: plan_throw(q, qd, lim)),
           "sample_ms": 1e3 * fastest(lambda: tr.sample(ts)),
           "check_ms": 1e3 * fastest(lambda: tr.check(lim))}
    report = with_machine("trajectory", out, before)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{n} joints: plan {out['plan_ms']:.2f} ms, sample {args.samples} times {out['sample_ms']:.2f} ms, "
              f"check every limit {out['check_ms']:.2f} ms (fastest of 5)")
        print(f"  {load_line(report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
