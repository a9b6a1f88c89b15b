"""Accuracy of a validated throw in air against the integrator and the timestep, and the effect of
letting the air act on the arm's links: prints JSON (with the machine and its load before and after).

For the 6R with a tennis ball (drag, and drag with Magnus lift) under the validate defaults: the
landing error, its flight part (MuJoCo's ball against the drag ODE from the simulated release
state) and its tracking part, for RK4, implicitfast and implicit at 1, 0.5 and 0.25 ms; then the same
throw with the links left to MuJoCo's inertia-box drag, against the links kept out of the air: the
change in peak joint torques and in the landing.

    python benchmarks/air_accuracy.py [--arm 6r] [--ball tennis]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import simthrow.pipeline.throw as throw
from simthrow.flight import DragFlight, ball_named
from simthrow.model.arm import Arm
from simthrow.pipeline import ThrowConfig, plan, run

from _machine import load, stamp

INTEGRATORS = ("rk4", "implicitfast", "implicit")
TIMESTEPS = (1e-3, 5e-4, 2.5e-4)


def main() -> None:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="6r")
    ap.add_argument("--ball", default="tennis")
    args = ap.parse_args()
    arm = Arm.builtin(args.arm)
    rows = []
    for magnus in (False, True):
        flight = DragFlight(ball_named(args.ball), magnus=magnus)
        base = ThrowConfig(flight=flight)
        planned = plan(arm, base)
        for integ in INTEGRATORS:
            for h in TIMESTEPS:
                r = run(arm, base.with_(integrator=integ, timestep=h), planned=planned)
                d = r.decomposition
                rows.append({"flight": flight.name, "integrator": integ, "timestep": h,
                             "landing_error_mm": r.landing_error * 1e3,
                             "flight_shift_mm": float(np.linalg.norm(d.flight_shift)) * 1e3,
                             "tracking_shift_mm": float(np.linalg.norm(d.tracking_shift)) * 1e3,
                             "distance": r.distance})
    # links in the air (MuJoCo's default inertia-box drag) against kept out
    flight = DragFlight(ball_named(args.ball))
    cfg = ThrowConfig(flight=flight)
    out = run(arm, cfg)
    original = throw.scene_for
    throw.scene_for = lambda a, c: original(a, c, arm_in_air=True)
    try:
        inside = run(arm, cfg, planned=plan(arm, cfg, solution=out.planned))
    finally:
        throw.scene_for = original
    links = {"peak_torque_links_out": out.torques.peak_torque, "peak_torque_links_in": inside.torques.peak_torque,
             "peak_torque_change": (np.asarray(inside.torques.peak_torque) - np.asarray(out.torques.peak_torque)),
             "landing_error_links_out_mm": out.landing_error * 1e3,
             "landing_error_links_in_mm": inside.landing_error * 1e3,
             "landing_shift_mm": float(np.linalg.norm(inside.landing - out.landing)) * 1e3}
    print(json.dumps({"arm": args.arm, "ball": args.ball, **stamp(before),
                      "integrators": rows,
                      "links": {k: np.asarray(v).tolist() if not isinstance(v, float) else v
                                for k, v in links.items()}},
                     indent=2))


if __name__ == "__main__":
    main()
