"""``simthrow ktop``: the kinematic trajectory optimisation problem, recast over the release state (Eq. 16)."""

from __future__ import annotations

from simthrow.cli.common import (
    add_air_options,
    add_arm_options,
    add_limit_options,
    solve_and_print,
)
from simthrow.cli.rsop import add_local_option, procedure_name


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
    return solve_and_print(args, "ktop")
