"""``simthrow ktop``: the kinematic trajectory optimisation problem, recast over the release state (Eq. 16)."""

from __future__ import annotations

from simthrow.optimize.solve import optimize
from simthrow.cli.common import add_arm_options, arm_from_args, positive_limits, solution_summary
from simthrow.cli.rsop import add_local_option, procedure_name


def add_parser(sub) -> None:
    p = sub.add_parser("ktop", help="farthest throw reachable from rest under acceleration (and jerk) limits (Eq. 16)",
                       description="Solve the kinematic trajectory optimisation problem: the farthest "
                       "throw the arm can reach from rest and stop from, within its position, speed, "
                       "acceleration and optionally jerk limits.")
    add_arm_options(p)
    p.add_argument("--accel", type=positive_limits, metavar="A",
                   help="acceleration limit [rad/s^2]: one value or a comma-separated list per joint "
                   "(required unless the model's limit file gives one)")
    p.add_argument("--jerk", type=positive_limits, metavar="J",
                   help="jerk limit [rad/s^3], one value or a list (default: acceleration limit only)")
    p.add_argument("--procedure", type=procedure_name, metavar="OPT",
                   help="run one trial of a study procedure (opt1..opt11) instead of the multi-start solve")
    add_local_option(p)
    p.set_defaults(run=run)


def run(args) -> int:
    arm = arm_from_args(args)
    sol = optimize(arm, "ktop", accel=args.accel, jerk=args.jerk, qdot_max=args.velocity, seed=args.seed,
                   procedure=args.procedure, local=args.local)
    print(sol.to_json() if args.json else solution_summary(sol))
    return 0
