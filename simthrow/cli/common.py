"""Options and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math
import sys

from simthrow.model.arm import BUILTIN_ARMS, Arm, shipped_arms
from simthrow.model.limits import DEFAULT_ACCEL, DEFAULT_JERK, LimitOverrides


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


def add_planned_limit_options(parser: argparse.ArgumentParser) -> None:
    """--accel and --jerk of a command that plans a trajectory (the defaults of
    :func:`simthrow.model.limits.resolve_limits` with ``purpose="trajectory"``)."""
    add_limit_options(parser, accel_default=f"the model's limit file, else {DEFAULT_ACCEL:g}",
                      jerk_default=f"the model's limit file, else {DEFAULT_JERK:g}")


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


# --- ball and air ----------------------------------------------------------------------------------

def _number(text: str) -> float:
    """An argparse type: one number (its domain is checked by the library, with the reason)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def add_air_options(parser: argparse.ArgumentParser) -> None:
    """The ball and the air it flies through: --ball NAME or a custom --ball-mass KG --ball-radius M
    --drag-coefficient CD (each overrides that value of --ball), --air-density, --air-viscosity, and
    the switches --drag and --magnus (spin lift; implies --drag). Without the switches the flight is
    the study's vacuum (the ball's mass and radius still go into the MuJoCo scene)."""
    from simthrow.flight.balls import BALLS, SEA_LEVEL

    group = parser.add_argument_group("ball and air (spec section 7)")
    group.add_argument("--ball", metavar="NAME",
                       help=f"the thrown ball: {', '.join(BALLS)} (default point, the study's point mass)")
    group.add_argument("--ball-mass", type=_number, metavar="KG", help="ball mass [kg] (custom ball)")
    group.add_argument("--ball-radius", type=_number, metavar="M", help="ball radius [m] (custom ball)")
    group.add_argument("--drag-coefficient", type=_number, metavar="CD",
                       help="drag coefficient C_d of the ball at throwing speeds (custom ball)")
    group.add_argument("--air-density", type=_number, metavar="RHO",
                       help=f"air density [kg/m^3] (default {SEA_LEVEL.density:g}, 20 C at sea level)")
    group.add_argument("--air-viscosity", type=_number, metavar="MU",
                       help=f"air dynamic viscosity [Pa s] (default {SEA_LEVEL.viscosity:g})")
    group.add_argument("--drag", action="store_true", help="fly the ball through air (quadratic and viscous drag)")
    group.add_argument("--magnus", action="store_true",
                       help="add the Magnus lift of the ball's spin (the hand's angular velocity); implies --drag")


def ball_from_args(args):
    """The ball of the parsed options: --ball (default the point mass) with any custom value on top."""
    from dataclasses import replace

    from simthrow.flight.balls import POINT, ball_named, custom_ball

    base = ball_named(args.ball) if getattr(args, "ball", None) else POINT
    custom = {k: getattr(args, a, None) for k, a in (("mass", "ball_mass"), ("radius", "ball_radius"),
                                                     ("drag_coefficient", "drag_coefficient"))}
    given = {k: v for k, v in custom.items() if v is not None}
    if not given:
        return base
    if "drag_coefficient" in given:  # a user's coefficient must be positive (the library says why)
        custom_ball(given.get("mass", base.mass), given.get("radius", base.radius), given["drag_coefficient"])
    name = "custom" if base is POINT else f"{base.name} (custom)"
    return replace(base, name=name, **given)


def flight_from_args(args):
    """(ball, flight model) of the parsed options: the vacuum unless --drag or --magnus."""
    from simthrow.flight import VACUUM, Air, DragFlight

    ball = ball_from_args(args)
    drag = bool(getattr(args, "drag", False) or getattr(args, "magnus", False))
    density, viscosity = getattr(args, "air_density", None), getattr(args, "air_viscosity", None)
    if not drag:
        if density is not None or viscosity is not None:
            raise CliError("--air-density and --air-viscosity need --drag (without it the ball flies in vacuum)")
        return ball, VACUUM
    if not ball.drag_coefficient > 0:
        raise CliError("--drag needs a ball with a drag coefficient: --ball NAME or --drag-coefficient CD "
                       "(the study's point mass has none)")
    defaults = Air()
    air = Air(density=defaults.density if density is None else density,
              viscosity=defaults.viscosity if viscosity is None else viscosity)
    return ball, DragFlight(ball, air, magnus=bool(getattr(args, "magnus", False)))


def air_solution_dict(sol, ball, flight, cmp) -> dict:
    """rsop/ktop JSON in air: the solution (``distance`` in air) plus ``ball``, ``air``, ``flight`` and
    the comparison with the vacuum optimum (``vacuum_optimum_in_air`` ...)."""
    out = sol.to_dict()
    out.update({"ball": ball.to_dict(), "air": flight.air.to_dict(), "flight": flight.name})
    out.update(cmp.to_dict())
    return out


def air_summary(sol, flight, cmp) -> str:
    """solution_summary plus the air lines."""
    rel, vrel = cmp.to_dict()["release"], cmp.to_dict()["vacuum_optimum"]["release"]
    lines = [solution_summary(sol),
             f"  flight            {flight.name}: ball {flight.ball.name} ({flight.ball.mass * 1e3:g} g, "
             f"r {flight.ball.radius * 1e3:g} mm, C_d {flight.ball.drag_coefficient:g}), air "
             f"{flight.air.density:g} kg/m^3, {flight.air.viscosity:g} Pa s",
             f"  vacuum optimum    {cmp.vacuum.distance:.4f} m in vacuum, {cmp.vacuum_in_air:.4f} m flown in air",
             f"  air optimum gains {cmp.gain * 1e3:.2f} mm over the vacuum optimum flown in air",
             f"  release (air)     {rel['speed']:.3f} m/s at {rel['angle']:.2f} deg from {rel['height']:.3f} m "
             f"(vacuum optimum: {vrel['speed']:.3f} m/s at {vrel['angle']:.2f} deg from {vrel['height']:.3f} m)"]
    return "\n".join(lines)


def solve_and_print(args, problem: str) -> int:
    """The body of ``simthrow rsop`` and ``simthrow ktop``: solve the problem (in the chosen flight
    model), print the solution (in air: beside the vacuum optimum flown in air), return 0."""
    from simthrow.io import to_json
    from simthrow.optimize.solve import optimize

    arm = arm_from_args(args)
    ball, flight = flight_from_args(args)
    limits = limits_from_args(args)
    sol = optimize(arm, problem, limits=limits, seed=args.seed, procedure=args.procedure, flight=flight,
                   local=args.local)
    if flight.name == "vacuum":
        print(sol.to_json() if args.json else solution_summary(sol))
        return 0
    from simthrow.optimize.air import compare_with_vacuum

    cmp = compare_with_vacuum(arm, problem, flight, limits=limits, seed=args.seed, air=sol)
    print(to_json(air_solution_dict(sol, ball, flight, cmp)) if args.json else air_summary(sol, flight, cmp))
    return 0
