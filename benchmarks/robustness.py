"""Speed of ``simthrow robustness``: simulated throws per second (one arm rollout, then one MuJoCo
ball flight per throw, in parallel), and the agreement of those flights with the flight model.

Target: 1000 throws in under 30 s on a 2-core machine. The planning (optimisation and Ruckig) is
done once before the clock starts; the time covers the arm rollout, the ball states and all flights,
worker start-up included.

    python benchmarks/robustness.py                  # 6r, 1000 throws, 2 ms jitter, 1 % speed error
    python benchmarks/robustness.py --arm ur5e --trials 2000 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from simthrow.model.arm import Arm
from simthrow.pipeline import plan
from simthrow.pipeline.robustness import robustness

from _machine import load, stamp


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arm", default="6r")
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--jitter", type=float, default=0.002)
    parser.add_argument("--speed-error", type=float, default=0.01)
    parser.add_argument("--jobs", type=int, default=None)
    args = parser.parse_args(argv)
    arm = Arm.builtin(args.arm)
    planned = plan(arm)
    sol, traj = planned.solution, planned.trajectory
    kw = dict(jitter=args.jitter, speed_error=args.speed_error, trials=args.trials, seed=0)
    load_before = load()
    start = time.perf_counter()
    rep = robustness(arm, traj, sol.landing, flight="mujoco", jobs=args.jobs, **kw)
    wall = time.perf_counter() - start
    start = time.perf_counter()
    ref = robustness(arm, traj, sol.landing, flight="model", **kw)
    wall_model = time.perf_counter() - start
    out = {"benchmark": "robustness", "arm": args.arm, "trials": args.trials, "jitter_s": args.jitter,
           "speed_error": args.speed_error, "jobs": args.jobs or os.cpu_count(),
           "mujoco_flights_s": round(wall, 3), "throws_per_s": round(args.trials / wall, 1),
           "model_flights_s": round(wall_model, 4),
           "max_landing_difference_m": float(np.max(np.abs(rep.landings - ref.landings))),
           "std_along_m": rep.std_along, "predicted_std_along_m": rep.predicted_std_along,
           **stamp(load_before)}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
