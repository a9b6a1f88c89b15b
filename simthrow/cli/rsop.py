"""``simthrow rsop``: the release state optimisation problem (Eq. 8)."""

from __future__ import annotations

from simthrow.optimize.solve import optimize
from simthrow.cli.common import add_arm_options, arm_from_args, limits_from_args, solution_summary
from simthrow.optimize.solvers import PROCEDURES, check_procedure


def add_parser(sub) -> None:
    p = sub.add_parser("rsop", help="farthest release state within position and speed limits (Eq. 8)",
                       description="Solve the release state optimisation problem: the farthest throw "
                       "of an arm within its joint position and speed limits, an upper bound for any "
                       "real throw.")
    add_arm_options(p)
    p.add_argument("--procedure", type=procedure_name, metavar="OPT",
                   help=f"run one trial of a study procedure ({', '.join(PROCEDURES)}) instead of the "
                   "multi-start solve")
    p.set_defaults(run=run)


def procedure_name(text: str) -> str:
    import argparse

    try:
        return check_procedure(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def run(args) -> int:
    arm = arm_from_args(args)
    sol = optimize(arm, "rsop", limits=limits_from_args(args), seed=args.seed, procedure=args.procedure)
    print(sol.to_json() if args.json else solution_summary(sol))
    return 0
