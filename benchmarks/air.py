"""Speed of the optimisation and the validation in air against vacuum, in the same run: a KTOP solve
(multi-start default) and a whole validate (optimise, plan, simulate) per arm, in vacuum, with drag
(tennis ball) and with drag and Magnus lift. The fastest of ``--repeat`` runs after one warm-up
counts. Prints JSON with the machine and its load before and after.

    python benchmarks/air.py [--arm 6r] [--repeat 3] [--ball tennis]
"""

from __future__ import annotations

import argparse
import json
import time

from simthrow.flight import VACUUM, DragFlight, ball_named
from simthrow.model.arm import Arm
from simthrow.optimize.solve import optimize
from simthrow.pipeline import ThrowConfig, run

from _machine import load, stamp


def _fastest(fn, repeat: int):
    fn()
    best, out = float("inf"), None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench(arm_name: str, ball: str, repeat: int, accel: float) -> list:
    arm = Arm.builtin(arm_name)
    rows = []
    for flight in (VACUUM, DragFlight(ball_named(ball)), DragFlight(ball_named(ball), magnus=True)):
        t_solve, sol = _fastest(lambda: optimize(arm, "ktop", accel=accel, flight=flight), repeat)
        t_val, rep = _fastest(lambda: run(arm, ThrowConfig(flight=flight)), repeat)
        rows.append({"arm": arm_name, "flight": flight.name, "ktop_accel": accel, "ktop_solve_s": round(t_solve, 4),
                     "ktop_distance": sol.distance, "validate_s": round(t_val, 4),
                     "validate_stages_s": {k: round(v, 4) for k, v in rep.timings.items()},
                     "landing_error_mm": rep.landing_error * 1e3})
    return rows


def main() -> None:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", action="append", help="arm (repeatable; default rr, rrr, 6r)")
    ap.add_argument("--ball", default="tennis")
    ap.add_argument("--accel", type=float, default=1.0, help="KTOP acceleration limit [rad/s^2] (default 1)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    results = [r for name in (args.arm or ["rr", "rrr", "6r"]) for r in bench(name, args.ball, args.repeat, args.accel)]
    print(json.dumps({"benchmark": "air", "repeat": args.repeat, "results": results,
                      **stamp(before)},
                     indent=2))


if __name__ == "__main__":
    main()
