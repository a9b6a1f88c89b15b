"""``simthrow design``: kinematic design with throwing capacity (spec section 6)."""

from __future__ import annotations

import argparse

from simthrow.cli.common import ArgumentParser, grid_count, grid_step, positive_number
from simthrow.cli.experiment import _emit, add_run_options, run_settings


def weight_list(text: str) -> list:
    """Comma-separated weights A in [0, 1]."""
    parts = [p for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError("give at least one weight A in [0, 1]")
    values = []
    for p in parts:
        try:
            a = float(p)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {p.strip()!r}") from None
        if not 0.0 <= a <= 1.0:
            raise argparse.ArgumentTypeError(f"weights must lie in [0, 1], got {p.strip()}")
        values.append(a)
    return list(dict.fromkeys(values))


def add_parser(sub) -> None:
    p = sub.add_parser("design", help="link lengths that throw farthest (RR, 6R design studies)",
                       description="Design studies: the KTOP distance (qdot_max pi rad/s, qddot_max 10 "
                       "rad/s^2) as a design objective, over link lengths of a fixed total reach.")
    kinds = p.add_subparsers(dest="design", metavar="ARM", parser_class=ArgumentParser)
    kinds.required = True

    rr = kinds.add_parser("rr", help="L1 of an RR arm with L1 + L2 = 1 m, trading workspace for distance",
                          description="The RR design: f(L1) = A Ws/Ws_max + (1 - A) Dc/Dc_max over L1 "
                          "in [0, L], and the optimal L1 for each weight A.")
    rr.add_argument("--weights", type=weight_list, default=[0.0, 0.25, 0.5, 0.75, 1.0], metavar="LIST",
                    help="workspace weights A in [0, 1] (default 0,0.25,0.5,0.75,1)")
    rr.add_argument("--points", type=grid_count, default=41, metavar="N",
                    help="grid points of L1 in [0, L] (default 41, at least 3)")
    add_common(rr)
    rr.set_defaults(run=run_rr)

    six = kinds.add_parser("6r", help="L2, L34, L56 of the 6R with L2 + L34 + L56 = 1 m",
                           description="The 6R design: the KTOP distance over (L34, L56) with L2 = 1 - "
                           "L34 - L56, each >= 0.1 m and none longer than the other two together; the "
                           "optimum from L = 1/3 each.")
    six.add_argument("--step", type=grid_step, default=0.025, metavar="DL",
                     help="grid spacing of L34 and L56 [m] (default 0.025)")
    add_common(six)
    six.set_defaults(run=run_6r)


def add_common(parser) -> None:
    parser.add_argument("--accel", type=positive_number, default=10.0, metavar="A",
                        help="acceleration limit of every joint [rad/s^2] (default 10)")
    parser.add_argument("--velocity", type=positive_number, default=None, metavar="V",
                        help="speed limit of every joint [rad/s] (default pi)")
    add_run_options(parser, seed=True, json=True)


def _limits(args) -> dict:
    from simthrow.experiments.design import DESIGN_VELOCITY

    return dict(accel=args.accel, velocity=args.velocity or DESIGN_VELOCITY, seed=args.seed)


def run_rr(args) -> int:
    from simthrow.experiments import report
    from simthrow.experiments.design import rr_design

    kw = run_settings(args)
    design = rr_design(weights=args.weights, points=args.points, **_limits(args), **kw)
    written = report.write_rr_design(args.out, design) if args.out else []
    return _emit(args, design, report.rr_design_rows(design).markdown(), written)


def run_6r(args) -> int:
    from simthrow.experiments import report
    from simthrow.experiments.design import sixr_design

    kw = run_settings(args)
    design = sixr_design(step=args.step, **_limits(args), **kw)
    written = report.write_sixr_design(args.out, design) if args.out else []
    return _emit(args, design, report.sixr_design_rows(design).markdown(), written)
