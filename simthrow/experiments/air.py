"""What air does to the farthest planned throw of each arm, per ball (docs/air.md).

For one arm and one ball, with the validate defaults (KTOP, the model's limits or 10 rad/s^2 and
100 rad/s^3, seed 0), every optimum from a wider multi-start than the default (:data:`STARTS` local
solves from the best of :data:`POPULATION` random states): with the default 12 of 2000 the vacuum
KTOP of the UR5e and the Panda under these limits ends on different local optima for different seeds
(UR5e 4.047 / 4.141 / 4.237 m), which would make the comparison of vacuum and air optima meaningless;
with 128 of 8000, seeds 0-3 agree on the Panda in vacuum and in air.

- ``vacuum``: the vacuum optimum's distance [m] (the study's number);
- ``vacuum_in_air_predicted`` / ``_simulated``: that same planned throw with the ball flying in air,
  as the drag model predicts it and as MuJoCo's fluid model simulates it;
- ``air_predicted`` / ``air_simulated``: the throw optimised for air (the KTOP in the drag model),
  predicted and simulated;
- ``gain``: air_predicted - vacuum_in_air_predicted [m], what re-optimising for air buys;
- ``spin_predicted`` / ``spin_simulated``: the Magnus lift's share [m]: the throw optimised with drag
  and Magnus lift, its distance with lift minus its distance without (the drag model's prediction
  of the same release state; simulated: the scene with and without lift);
- the release (speed [m/s], angle [deg], height [m]) of the vacuum and of the air optimum.

Run: ``python -m simthrow.experiments.air OUT.json`` (progress bar on stderr).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from tqdm import tqdm

from simthrow.flight import VACUUM, DragFlight, ball_named
from simthrow.io import atomic_write, jsonable
from simthrow.model.arm import Arm
from simthrow.model.limits import LimitOverrides, resolve_limits
from simthrow.optimize.air import release_summary
from simthrow.optimize.solve import problem_for, solution_from
from simthrow.optimize.solvers import solve
from simthrow.pipeline import ThrowConfig, plan, run

STARTS = 128
POPULATION = 8000
ARMS = ("rr", "rrr", "6r", "ur5e", "panda")
BALLS = ("tennis", "baseball", "table_tennis", "softball")


def global_solution(arm: Arm, flight, seed: int = 0):
    """The KTOP optimum under the validate defaults from the wide multi-start (module docstring)."""
    limits = LimitOverrides.scaled(1.0, resolve_limits(arm.limits, LimitOverrides(), purpose="trajectory"))
    prob = problem_for(arm, "ktop", limits=limits, flight=flight)
    t0 = time.perf_counter()
    result = solve(prob, seed=seed, starts=STARTS, population=POPULATION)
    return solution_from(arm, prob, result, procedure="multistart", seed=seed, solve_time=time.perf_counter() - t0)


def _run(arm: Arm, cfg: ThrowConfig, solution):
    return run(arm, cfg, planned=plan(arm, cfg, solution=solution))


def air_row(arm: Arm, ball_name: str, vacuum=None, seed: int = 0) -> dict:
    ball = ball_named(ball_name)
    drag = DragFlight(ball)
    spin = DragFlight(ball, magnus=True)
    cfg_d = ThrowConfig(seed=seed, flight=drag)
    cfg_m = ThrowConfig(seed=seed, flight=spin)
    vs = vacuum if vacuum is not None else global_solution(arm, VACUUM, seed)
    pv, vv = np.array(vs.release_position), np.array(vs.release_velocity)
    vac_in_air_pred = float(np.linalg.norm(drag.landing(pv, vv).point))
    vac_in_air_sim = _run(arm, cfg_d, vs).distance
    air = _run(arm, cfg_d, global_solution(arm, drag, seed))
    mag = _run(arm, cfg_m, global_solution(arm, spin, seed))
    ms = mag.planned
    pm, vm = np.array(ms.release_position), np.array(ms.release_velocity)
    no_lift_pred = float(np.linalg.norm(drag.landing(pm, vm).point))
    mag_no_lift_sim = _run(arm, cfg_d, ms).distance
    return jsonable({
        "arm": arm.name, "ball": ball_name, "vacuum": vs.distance,
        "vacuum_in_air_predicted": vac_in_air_pred, "vacuum_in_air_simulated": vac_in_air_sim,
        "air_predicted": air.planned.distance, "air_simulated": air.distance,
        "air_landing_error": air.landing_error, "gain": air.planned.distance - vac_in_air_pred,
        "spin_predicted": ms.distance - no_lift_pred, "spin_simulated": mag.distance - mag_no_lift_sim,
        "magnus_landing_error": mag.landing_error,
        "release_angular_velocity": mag.release_angular_velocity,
        "vacuum_release": release_summary(pv, vv),
        "air_release": release_summary(air.planned.release_position, air.planned.release_velocity)})


def air_table(arms=ARMS, balls=BALLS, seed: int = 0, progress: bool = True) -> list:
    rows = []
    bar = tqdm(total=len(arms) * len(balls), desc="air table", file=sys.stderr, disable=not progress)
    for name in arms:
        arm = Arm.builtin(name)
        vacuum = global_solution(arm, VACUUM, seed)
        for b in balls:
            rows.append(air_row(arm, b, vacuum=vacuum, seed=seed))
            bar.update()
    bar.close()
    return rows


def markdown(rows: list) -> str:
    head = ("| arm | ball | vacuum optimum [m] | flown in air, predicted / simulated [m] | air optimum, "
            "predicted / simulated [m] | gain [mm] | air landing error [mm] | spin share, predicted / "
            "simulated [mm] |\n|---|---|---|---|---|---|---|---|\n")
    lines = [f"| {r['arm']} | {r['ball']} | {r['vacuum']:.4f} | {r['vacuum_in_air_predicted']:.4f} / "
             f"{r['vacuum_in_air_simulated']:.4f} | {r['air_predicted']:.4f} / {r['air_simulated']:.4f} | "
             f"{r['gain'] * 1e3:.2f} | {r['air_landing_error'] * 1e3:.4f} | {r['spin_predicted'] * 1e3:+.2f} / "
             f"{r['spin_simulated'] * 1e3:+.2f} |" for r in rows]
    return head + "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    rows = air_table()
    if argv:
        atomic_write(argv[0], json.dumps(rows, indent=2))
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
