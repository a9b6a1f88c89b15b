"""Benchmark: landing of one release state in air (compiled path), per state in a vectorised batch,
and with its exact gradient, for each catalogue ball; vacuum alongside.

    python benchmarks/flight.py [--states N] [--repeat R]

Prints JSON (per-landing times in microseconds, the median of R repeats, the machine and its load).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from simthrow.flight import VACUUM, DragFlight, ball_named
from simthrow.flight import drag as D
from simthrow.flight.balls import BALLS

from _machine import load, stamp


def _median_us(fn, count: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / count)
    return float(np.median(times) * 1e6)


def bench(states: int, repeat: int) -> dict:
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.5, 0.5, (states, 3)) + [0, 0, 1.2]
    v = np.column_stack([rng.uniform(2, 12, states), rng.uniform(-2, 2, states), rng.uniform(0, 8, states)])
    w = rng.uniform(-30, 30, (states, 3))
    rows = []
    for name in BALLS:
        if name == "point":
            continue
        for magnus in (False, True):
            f = DragFlight(ball_named(name), magnus=magnus)
            y = np.zeros(9)
            y[:3], y[3:6], y[6:] = p[0], v[0], w[0]
            grad = np.empty((2, 9))
            prm = f._prm
            D.landing_one(y, prm, magnus, f.step, D.MAX_TIME)
            D.landing_and_gradient(y, prm, magnus, f.step, D.MAX_TIME, grad)
            f.landing(p[:4], v[:4], w[:4])
            n1 = 2000
            kernel = _median_us(lambda: [D.landing_one(y, prm, magnus, f.step, D.MAX_TIME) for _ in range(n1)],
                                n1, repeat)
            kgrad = _median_us(lambda: [D.landing_and_gradient(y, prm, magnus, f.step, D.MAX_TIME, grad)
                                        for _ in range(n1)], n1, repeat)
            method = _median_us(lambda: [f.landing(p[0], v[0], w[0]) for _ in range(200)], 200, repeat)
            mgrad = _median_us(lambda: [f.landing_gradient(p[0], v[0], w[0]) for _ in range(200)], 200, repeat)
            batch = _median_us(lambda: f.landing(p, v, w), states, repeat)
            rows.append({"ball": name, "flight": f.name, "step_ms": 1e3 * f.step,
                         "one_compiled_us": kernel, "one_gradient_compiled_us": kgrad,
                         "one_python_us": method, "one_gradient_python_us": mgrad,
                         "vectorised_per_state_us": batch})
    vac = _median_us(lambda: VACUUM.landing(p, v), states, repeat)
    return {"states": states, "repeat": repeat, "drag": rows, "vacuum_vectorised_per_state_us": vac}


def main() -> None:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(json.dumps({**bench(args.states, args.repeat), **stamp(before)}, indent=2))


if __name__ == "__main__":
    main()
