"""``simthrow ktop``: the kinematic trajectory optimisation problem, recast over the release state (Eq. 16)."""

from __future__ import annotations

from simthrow.cli.common import (
    add_air_options,
    add_arm_options,
    add_limit_options,
    air_solution_dict,
    air_summary,
    arm_from_args,
    flight_from_args,
    limits_from_args,
    solution_summary,
)
from simthrow.cli.rsop import add_local_option, procedure_name
from simthrow.io import to_json
from simthrow.optimize.solve import optimize


def add_parser(sub) -> None:
    p = sub.add_parser("ktop", help="farthest throw reachable from rest under acceleration (and jerk) limits (Eq. 16)",
                       description="Solve the kinematic trajectory optimisation problem: the farthest "
                       "throw the arm can reach from rest and stop from, within its position, speed, "
                       "acceleration and optionally jerk limits.")
    add_arm_options(p)
    add_air_options(p)
    add_limit_options(p, accel_default="the model's limit file; required without one",
                      jerk_default="the model's limit file, else none: acceleration limit only")
    p.add_argument("--procedure", type=procedure_name, metavar="OPT",
                   help="run one trial of a study procedure (opt1..opt11) instead of the multi-start solve")
    add_local_option(p)
    p.set_defaults(run=run)


def run(args) -> int:
    arm = arm_from_args(args)
    ball, flight = flight_from_args(args)
    limits = limits_from_args(args)
    sol = optimize(arm, "ktop", limits=limits, seed=args.seed, procedure=args.procedure, flight=flight,
                   local=args.local)
    if flight.name == "vacuum":
        print(sol.to_json() if args.json else solution_summary(sol))
        return 0
    from simthrow.optimize.air import compare_with_vacuum

    cmp = compare_with_vacuum(arm, "ktop", flight, limits=limits, seed=args.seed, air=sol)
    print(to_json(air_solution_dict(sol, ball, flight, cmp)) if args.json else air_summary(sol, flight, cmp))
    return 0
