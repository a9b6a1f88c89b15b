"""Speed of one validation (simthrow.pipeline.throw.validate): KTOP optimisation, Ruckig trajectory and limit
check, MuJoCo rollout, per arm and limit set, with the landing error each run achieves.

Each configuration is run ``--repeat`` times after one warm-up run (numba compilation and first
calls are not part of the measurement); the fastest run counts, per stage.

    python benchmarks/validate.py                       # rr, rrr, 6r; (10, 100) and (1, 20)
    python benchmarks/validate.py --arm 6r --limits 1,20 --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import mujoco

from simthrow.model.arm import Arm
from simthrow.pipeline.throw import validate

from _machine import load, load_line, with_machine

LIMIT_SETS = ((10.0, 100.0), (1.0, 20.0))
"""(acceleration [rad/s^2], jerk [rad/s^3]) on every joint: the CLI defaults and the slow set."""


def parse_limits(text: str):
    accel, jerk = (float(x) for x in text.split(","))
    return accel, jerk


def run(arm: Arm, accel: float, jerk: float, repeat: int) -> dict:
    validate(arm, accel=accel, jerk=jerk)  # warm-up
    best = {}
    total = float("inf")
    for _ in range(max(1, repeat)):
        start = time.perf_counter()
        report = validate(arm, accel=accel, jerk=jerk)
        total = min(total, time.perf_counter() - start)
        for key, value in report.timings.items():
            best[key] = min(best.get(key, float("inf")), value)
    r = report.rollout
    return {"arm": arm.name, "accel": accel, "jerk": jerk, "total_s": round(total, 4),
            **{f"{k}_s": round(v, 4) for k, v in best.items()},
            "steps": r.n_steps, "simulate_us_per_step": round(best["simulate"] / r.n_steps * 1e6, 2),
            "landing_error_mm": round(report.landing_error * 1e3, 5)}


def main(argv=None) -> int:
    before = load()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arm", action="append", choices=("rr", "rrr", "6r"),
                        help="arm (repeatable; default all three)")
    parser.add_argument("--limits", action="append", type=parse_limits, metavar="A,J",
                        help="acceleration and jerk limits (repeatable; default 10,100 and 1,20)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per configuration; the fastest counts (default 3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    arms = args.arm or ["rr", "rrr", "6r"]
    limit_sets = args.limits or list(LIMIT_SETS)

    results = []
    for name in arms:
        arm = Arm.builtin(name)
        for accel, jerk in limit_sets:
            results.append(run(arm, accel, jerk, args.repeat))
    report = with_machine("validate", results, before, repeat=max(1, args.repeat))
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"validate (optimise, plan, simulate), fastest of {report['repeat']}, mujoco {mujoco.__version__}")
        print(f"  {load_line(report)}")
        print("  arm  accel  jerk   total    optimise  plan     simulate  steps  us/step  landing error")
        for r in results:
            print(f"  {r['arm']:<4} {r['accel']:5g} {r['jerk']:5g}  {r['total_s'] * 1e3:6.0f} ms "
                  f"{r['optimize_s'] * 1e3:6.0f} ms {r['plan_s'] * 1e3:5.1f} ms {r['simulate_s'] * 1e3:6.0f} ms "
                  f"{r['steps']:6d} {r['simulate_us_per_step']:7.1f}  {r['landing_error_mm']:.4f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
