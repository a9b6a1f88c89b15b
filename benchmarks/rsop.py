"""Benchmark: Opt9 (best of 100 random guesses, then one local solve) on each study arm.

    python benchmarks/rsop.py [--trials N] [--seed S] [--local sqp|slsqp|both] [--json]

Each trial is timed on its own, guess generation included, in this process (one core). Success is
the share of trials within 5 % of the best of the batch (spec section 3). The compiled kernels are
warmed up before timing. --local picks the local solver (default both: the compiled SQP and scipy's
SLSQP on the same trials). The JSON carries the machine's load (os.getloadavg) before and after.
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
from simthrow.optimize.solvers import run_procedure

from _machine import load, load_line, with_machine


def bench(arm_name: str, trials: int, seed: int, procedure: str = "opt9", local: str = "sqp") -> dict:
    arm = Arm.builtin(arm_name)
    prob = problem_for(arm, "rsop")
    run_procedure(prob, procedure, np.random.default_rng(0), local=local)  # warm-up (kernel load)
    values, times = [], []
    for t in tqdm(range(trials), desc=f"{arm_name} {procedure} {local}", leave=False, file=sys.stderr):
        rng = np.random.default_rng([seed, t])
        t0 = time.perf_counter()
        r = run_procedure(prob, procedure, rng, local=local)
        times.append(time.perf_counter() - t0)
        values.append(r.f)
    values = np.array(values)
    best = float(values.max())
    return {"arm": arm_name, "procedure": procedure, "local": local, "trials": trials, "best": best,
            "success_pct": float(100.0 * np.mean(values >= 0.95 * best)),
            "median_ms": float(1e3 * np.median(times)), "mean_ms": float(1e3 * np.mean(times))}


def main(argv=None) -> int:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--local", choices=("sqp", "slsqp", "both"), default="both")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.trials < 1:
        print("rsop.py: error: --trials must be >= 1", file=sys.stderr)
        return 2
    locals_ = ("sqp", "slsqp") if args.local == "both" else (args.local,)
    rows = [bench(name, args.trials, args.seed, local=loc) for name in ("rr", "rrr", "6r") for loc in locals_]
    if args.json:
        print(json.dumps(with_machine("rsop", rows, before), indent=2))
    else:
        print(f"{'arm':5} {'proc':6} {'local':6} {'trials':>6} {'best [m]':>9} {'success %':>9} "
              f"{'median ms':>9} {'mean ms':>8}")
        for r in rows:
            print(f"{r['arm']:5} {r['procedure']:6} {r['local']:6} {r['trials']:6d} {r['best']:9.4f} "
                  f"{r['success_pct']:9.1f} "
                  f"{r['median_ms']:9.3f} {r['mean_ms']:8.3f}")
        print(load_line(with_machine("rsop", rows, before)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
