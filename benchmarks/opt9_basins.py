"""Why Opt9 misses the 6R's optimum in about one trial in five: the basins of its guesses.

    python benchmarks/opt9_basins.py [--trials N] [--seed S] [--json]

For N Opt9 guesses (best of 100 random states, ranked by Eq. 12) this runs, from the same guess:
SLSQP and the compiled SQP (simthrow's two local solvers), scipy's L-BFGS-B and TNC (other bounded local methods), and a
projected gradient ascent with small steps (a discretised gradient flow, which stays in the basin
of attraction of the guess). If every method ends at an inferior local optimum for the same share
of guesses, the misses are a property of the guesses' basins, not of the local solver.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from scipy.optimize import minimize
from tqdm import tqdm

from simthrow.model.arm import Arm
from simthrow.optimize.solve import optimize, problem_for
from simthrow.optimize.solvers import initial_guess, solve_local

from _machine import load, load_line, with_machine


def gradient_flow(prob, X, steps=4000, rate=0.01):
    x = X.copy()
    for _ in tqdm(range(steps), desc="gradient flow", leave=False, file=sys.stderr):
        _, g = prob.value_and_gradient(x)
        x = np.clip(x + rate * g, prob.lower, prob.upper)
    return prob.value(x)


def main(argv=None) -> int:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="6r")
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    arm = Arm.builtin(args.arm)
    prob = problem_for(arm, "rsop")
    best = optimize(arm, "rsop").distance
    rng = np.random.default_rng(args.seed)
    X = np.array([initial_guess(prob, "opt9", rng) for _ in range(args.trials)])
    bounds = list(zip(prob.lower, prob.upper))

    def neg(x):
        f, g = prob.value_and_gradient_one(x)
        return -f, -g

    finals = {loc: np.array([solve_local(prob, x, local=loc).f
                             for x in tqdm(X, desc=loc, leave=False, file=sys.stderr)])
              for loc in ("slsqp", "sqp")}
    for method in ("L-BFGS-B", "TNC"):
        finals[method.lower()] = np.array([-minimize(neg, x, jac=True, method=method, bounds=bounds).fun
                                           for x in tqdm(X, desc=method, leave=False, file=sys.stderr)])
    finals["gradient_flow"] = gradient_flow(prob, X)
    rows = []
    for name, f in finals.items():
        rows.append({"method": name, "success_pct": float(100 * np.mean(f >= 0.95 * best)),
                     "optima": sorted({round(float(v), 3) for v in f if v < 0.95 * best})})
    same = float(100 * np.mean((finals["slsqp"] >= 0.95 * best) == (finals["gradient_flow"] >= 0.95 * best)))
    result = {"arm": args.arm, "trials": args.trials, "best": best, "rows": rows,
              "slsqp_and_gradient_flow_agree_pct": same}
    if args.json:
        print(json.dumps(with_machine("opt9_basins", result, before), indent=2))
        return 0
    print(f"{args.arm}: {args.trials} Opt9 guesses, global optimum {best:.4f} m")
    for r in rows:
        print(f"  {r['method']:14s} success {r['success_pct']:5.1f} %   inferior optima reached: {r['optima']}")
    print(f"  SLSQP and gradient flow succeed or fail on the same guess in {same:.1f} % of trials")
    print(f"  {load_line(with_machine('opt9_basins', result, before))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
