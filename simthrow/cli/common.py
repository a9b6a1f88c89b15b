"""Options and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math
import sys

from simthrow.model.arm import BUILTIN_ARMS, Arm, mjcf_dir, shipped_arms
from simthrow.model.limits import LimitOverrides


class CliError(Exception):
    """Bad command-line input; printed as one line, exit code 2."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line (and still exits with code 2)."""

    def error(self, message):
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


def positive_limits(text: str):
    """A limit option: one positive number for every joint, or a comma-separated list per joint."""
    parts = [p for p in str(text).split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected a positive number or a comma-separated list, got {text!r}")
    values = []
    for p in parts:
        try:
            x = float(p)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {p.strip()!r}") from None
        if not math.isfinite(x) or x <= 0:
            raise argparse.ArgumentTypeError(f"must be finite and positive, got {p.strip()}")
        values.append(x)
    return values[0] if len(values) == 1 else values


def jerk_limits(text: str):
    """The --jerk option: like :func:`positive_limits`, or ``none`` for no jerk limit."""
    if str(text).strip().lower() == "none":
        return False
    return positive_limits(text)


def int_at_least(minimum: int, maximum: int | None = None, why: str = ""):
    """An argparse type: an integer >= minimum (and <= maximum, with the reason ``why``)."""

    def parse(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if x < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {x}")
        if maximum is not None and x > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum:,}{why}, got {x:.3g}" if x > 1e15 else
                                             f"must be <= {maximum:,}{why}, got {x:,}")
        return x

    parse.__name__ = f"int_at_least_{minimum}"
    return parse


MAX_TRIALS = 1_000_000
"""Most trials (or repetitions) one experiment row may run: 11 procedures x 1e6 trials of the study's
table is already days of computing; the outcome arrays stay below a gigabyte."""
MAX_JOBS = 1024
"""Most worker processes an experiment may ask for."""
MAX_GRID = 100_001
"""Most grid points of a design study axis."""

trial_count = int_at_least(1, MAX_TRIALS, " (days of computing already)")
job_count = int_at_least(1, MAX_JOBS)
grid_count = int_at_least(3, MAX_GRID)


def grid_step(text: str) -> float:
    """The 6R design grid spacing [m]: in [0.005, 0.2] (the feasible L34, L56 range is [0.1, 0.5]; at
    0.005 m the grid already has about 3,000 feasible designs, each a KTOP solve)."""
    step = positive_number(text)
    if not 0.005 <= step <= 0.2:
        raise argparse.ArgumentTypeError(f"must lie in [0.005, 0.2] m, got {step:g}")
    return step


non_negative_int = int_at_least(0)
positive_int = int_at_least(1)


def positive_number(text: str) -> float:
    """An argparse type: one finite positive number."""
    value = positive_limits(text)
    if isinstance(value, list):
        raise argparse.ArgumentTypeError(f"expected one number, got {text!r}")
    return value


def add_arm_options(parser: argparse.ArgumentParser) -> None:
    """--arm NAME, or --model PATH --site NAME [--limits FILE]; --velocity override; --seed; --json."""
    group = parser.add_argument_group("arm")
    others = [name for name in shipped_arms() if name not in BUILTIN_ARMS]
    group.add_argument("--arm", help=f"a shipped arm: {', '.join(BUILTIN_ARMS)} (the study's)"
                       + (f", {', '.join(others)}" if others else ""))
    group.add_argument("--model", metavar="PATH", help="your own MJCF arm instead of --arm")
    group.add_argument("--site", metavar="NAME", help="end-effector site of --model (the ball centre)")
    group.add_argument("--limits", metavar="FILE", help="limit side file for --model "
                       "(default: MODEL.limits.toml next to the model, if present)")
    group.add_argument("--velocity", type=positive_limits, metavar="V",
                       help="joint speed limit override [rad/s]: one value or a comma-separated list")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")


def add_limit_options(parser: argparse.ArgumentParser, *, accel_default: str, jerk_default: str) -> None:
    """--accel and --jerk (--velocity comes with the arm options). The defaults named in the help are
    those of :func:`simthrow.model.limits.resolve_limits`."""
    group = parser.add_argument_group("limits")
    group.add_argument("--accel", type=positive_limits, metavar="A",
                       help=f"acceleration limit [rad/s^2]: one value or a comma-separated list per joint "
                       f"(default: {accel_default})")
    group.add_argument("--jerk", type=jerk_limits, metavar="J",
                       help=f"jerk limit [rad/s^3]: one value, a list, or 'none' for an acceleration-limited "
                       f"throw (default: {jerk_default})")


def limits_from_args(args) -> LimitOverrides:
    """The limit overrides of the parsed options (checked by the library)."""
    return LimitOverrides(velocity=args.velocity, accel=getattr(args, "accel", None), jerk=getattr(args, "jerk", None))


def arm_from_args(args) -> Arm:
    if args.model and args.arm:
        raise CliError("give either --arm or --model, not both")
    if args.model:
        return Arm.from_file(args.model, site=args.site, limits_file=args.limits)
    if args.site or args.limits:
        raise CliError("--site and --limits go with --model")
    if not args.arm:
        raise CliError(f"give --arm ({', '.join(BUILTIN_ARMS)}) or --model PATH --site NAME")
    return Arm.builtin(args.arm)


def fmt_vec(values, fmt: str = "{:+.4f}") -> str:
    return "[" + ", ".join(fmt.format(float(v)) for v in values) + "]"


def solution_summary(sol) -> str:
    """A readable multi-line summary of a ThrowSolution."""
    head = f"{sol.problem.upper()} of arm {sol.arm!r} ({sol.procedure}, seed {sol.seed})"
    if not sol.valid:
        return head + "\n  this trial ended on a release state that never reaches the landing plane"
    lines = [head, f"  distance          {sol.distance:.4f} m",
             f"  landing           {fmt_vec(sol.landing, '{:+.4f}')} m",
             f"  release position  {fmt_vec(sol.release_position)} m",
             f"  release velocity  {fmt_vec(sol.release_velocity)} m/s",
             f"  flight time       {sol.flight_time:.4f} s",
             f"  q                 {fmt_vec(sol.q)} rad",
             f"  qdot              {fmt_vec(sol.qdot)} rad/s"]
    if sol.problem == "ktop":
        lines.append(f"  accel limit       {fmt_vec(sol.accel, '{:g}')} rad/s^2")
        lines.append("  jerk limit        " + (fmt_vec(sol.jerk, "{:g}") + " rad/s^3" if sol.jerk else "none"))
        lines.append(f"  displacement dq   {fmt_vec(sol.displacement)} rad")
    lines.append(f"  solve time        {sol.solve_time * 1e3:.1f} ms")
    return "\n".join(lines)
