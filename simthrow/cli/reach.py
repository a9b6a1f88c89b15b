"""``simthrow reach``: where an arm can throw under its limits: by azimuth the least and the greatest
landing distance (for a planar arm, along its plane), and with --plot a map of the release-timing
sensitivity over the reachable set."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from simthrow.cli.common import (
    CliError,
    add_air_options,
    add_arm_options,
    add_planned_limit_options,
    arm_from_args,
    flight_from_args,
    limits_from_args,
    positive_int,
)
from simthrow.io import atomic_write, to_json
from simthrow.parallel import default_jobs
from simthrow.pipeline.config import ThrowConfig
from simthrow.pipeline.reach import DEFAULT_AZIMUTHS, ReachMap, reach, reach_plot


def add_parser(sub) -> None:
    p = sub.add_parser("reach", help="least and greatest throw distance by azimuth, and a timing-sensitivity map",
                       description="Compute the landing points an arm can hit under its limits (KTOP, Eq. 16): "
                       "by azimuth the least and the greatest distance from the base. With --plot, also the "
                       "timing sensitivity |dd/dt| of the robust and of the default aimed throw over a grid of "
                       "targets inside the reach.")
    add_arm_options(p)
    add_planned_limit_options(p)
    add_air_options(p)
    p.add_argument("--azimuths", type=positive_int, default=DEFAULT_AZIMUTHS, metavar="K",
                   help=f"number of azimuths over the full turn (default {DEFAULT_AZIMUTHS}; a planar arm has 2)")
    p.add_argument("--plot", metavar="PATH", help="write a PNG of the reach and the timing-sensitivity map")
    p.add_argument("--map", action="store_true", help="compute the timing-sensitivity map (implied by --plot)")
    p.add_argument("--jobs", type=positive_int, metavar="N", help="worker processes (default: the CPU count)")
    p.set_defaults(run=run)


def run(args) -> int:
    arm = arm_from_args(args)
    plot = None
    if args.plot:
        plot = Path(args.plot)
        if plot.suffix.lower() != ".png":
            raise CliError(f"--plot writes a PNG: give a path ending in .png, got {args.plot!r}")
        if not plot.resolve().parent.is_dir():
            raise CliError(f"cannot write {args.plot!r}: folder {str(plot.resolve().parent)!r} does not exist")
    ball, flight = flight_from_args(args)
    rm = reach(arm, ThrowConfig(limits=limits_from_args(args), seed=args.seed, flight=flight, ball=ball),
               azimuths=args.azimuths,
               sensitivity_map=bool(args.map or plot), jobs=args.jobs or default_jobs(),
               progress=sys.stderr.isatty())
    if plot is not None:
        atomic_write(plot, reach_plot(rm))
    print(to_json(rm) if args.json else summary(rm))
    return 0


def summary(rm: ReachMap) -> str:
    lines = [f"reach of arm {rm.arm!r} (accel {rm.accel[0]:g} rad/s^2, jerk "
             f"{'none' if rm.jerk is None else f'{rm.jerk[0]:g} rad/s^3'}): greatest {rm.greatest_overall:.4f} m",
             "  azimuth    least [m]  greatest [m]"]
    for az, lo, hi in zip(rm.azimuths, rm.least, rm.greatest):
        label = ("+x" if math.cos(az) > 0 else "-x") if rm.planar else f"{math.degrees(az):6.1f} deg"
        lines.append(f"  {label:>10} {lo:10.4f} {hi:12.4f}")
    if len(rm.map_targets):
        import numpy as np

        lines.append(f"  timing sensitivity over {len(rm.map_targets)} targets: robust median "
                     f"{np.nanmedian(rm.map_robust):.3g} m/s (max {np.nanmax(rm.map_robust):.3g}), default median "
                     f"{np.nanmedian(rm.map_plain):.3g} m/s (max {np.nanmax(rm.map_plain):.3g})")
    lines.append(f"  time {rm.time:.1f} s")
    return "\n".join(lines)
