"""``simthrow validate``: optimise a KTOP throw, plan it with Ruckig, simulate it in MuJoCo and compare
the simulated landing with the analytic one."""

from __future__ import annotations

import dataclasses
import time

from simthrow.io import to_json
from simthrow.simulate.rollout import INTEGRATORS
from simthrow.pipeline.validate import DEFAULT_ACCEL, DEFAULT_JERK, ValidationReport, trajectory_limits, validate
from simthrow.cli.common import add_arm_options, arm_from_args, fmt_vec, positive_limits, positive_number
from simthrow.render.overlay import summary_lines
from simthrow.render.video import render_throw
from simthrow.pipeline.torque_feasible import farthest_torque_feasible
from simthrow.cli.video import add_video_options, video_kwargs, video_path


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="simulate the farthest KTOP throw in MuJoCo and compare the landing with Dc",
                       description="Optimise the KTOP release state, build the Ruckig trajectory through it "
                       "(checked against every limit), execute it in MuJoCo with the ball in the weld until "
                       "the release, and report where the ball lands against the analytic landing point.")
    add_arm_options(p)
    add_video_options(p)
    p.add_argument("--accel", type=positive_limits, metavar="A",
                   help=f"acceleration limit [rad/s^2]: one value or a comma-separated list per joint "
                   f"(default: the model's limit file, else {DEFAULT_ACCEL:g})")
    p.add_argument("--jerk", type=positive_limits, metavar="J",
                   help=f"jerk limit [rad/s^3]: one value or a list (default: the model's limit file, "
                   f"else {DEFAULT_JERK:g})")
    p.add_argument("--torque-feasible", action="store_true",
                   help="scale the acceleration and jerk limits down until the whole trajectory needs no "
                   "more torque than the actuators' force ranges allow, then validate that throw")
    sim = p.add_argument_group("simulation")
    sim.add_argument("--timestep", type=positive_number, metavar="DT",
                     help="simulate with this timestep [s] instead of the model's")
    sim.add_argument("--integrator", choices=sorted(INTEGRATORS), type=str.lower,
                     help="simulate with this integrator instead of the model's (free flight is exact with rk4)")
    p.set_defaults(run=run)


def run(args) -> int:
    arm = arm_from_args(args)
    video = video_path(args, arm.model)  # a bad path fails now, before any simulation
    solution, scale = None, None
    if args.torque_feasible:
        accel, jerk = trajectory_limits(arm, args.accel, args.jerk)
        t0 = time.perf_counter()
        found = farthest_torque_feasible(arm, accel=accel, jerk=jerk, qdot_max=args.velocity, seed=args.seed)
        solution, scale = found.solution, found.scale
        search_time = time.perf_counter() - t0
    report = validate(arm, accel=args.accel, jerk=args.jerk, seed=args.seed, qdot_max=args.velocity,
                      solution=solution, timestep=args.timestep, integrator=args.integrator)
    if scale is not None:
        report = dataclasses.replace(report, torque_scale=scale,
                                     timings={"torque search": search_time, **report.timings})
    info = None
    if video is not None:
        r = report.rollout
        last = min(len(r.times), r.landing_index + 2)
        info = render_throw(r.model, r.times[:last], r.qpos[:last], video, release_time=r.release_time,
                     planned_landing=report.planned.landing, simulated_landing=report.landing,
                     overlay=summary_lines(report.arm, report.planned.landing, report.landing),
                     **video_kwargs(args))
    if args.json:
        out = report.to_dict()
        if info is not None:
            out["video"] = info.to_dict()
        print(to_json(out))
    else:
        print(summary(report))
        if info is not None:
            print(f"  video               {info.path} ({info.frames} frames {info.width}x{info.height} at "
                  f"{info.fps:g} frame/s, rendered in {info.render_seconds:.1f} s)")
    return 0


def summary(report: ValidationReport) -> str:
    """A readable multi-line summary of a validation."""
    sol, r, d, m = report.planned, report.rollout, report.decomposition, report.margins
    jerk = "none" if m.jerk is None else f"{m.jerk:+.3g}"
    mm = 1e3
    lines = [
        f"validate arm {report.arm!r} (accel {fmt_vec(sol.accel, '{:g}')} rad/s^2, "
        f"jerk {fmt_vec(sol.jerk, '{:g}') if sol.jerk else 'none'} rad/s^3, seed {sol.seed})",
        f"  planned distance    {sol.distance:.4f} m, landing {fmt_vec(sol.landing)} m",
        f"  trajectory          {report.trajectory.duration:.4f} s, release at {report.trajectory.release_time:.4f} s, "
        f"{'within limits' if report.within_limits else 'VIOLATES limits'}",
        f"  worst margins       position {m.position:+.3g} rad, velocity {m.velocity:+.3g} rad/s, "
        f"acceleration {m.acceleration:+.3g} rad/s^2, jerk {jerk} rad/s^3",
        f"  simulated distance  {report.distance:.4f} m, landing {fmt_vec(report.landing)} m "
        f"({r.n_steps} steps of {r.timestep * 1e3:g} ms)",
        f"  landing error       {report.landing_error * mm:.4f} mm",
        f"    arm tracking      {_norm(d.tracking_shift) * mm:.4f} mm "
        f"(|q err| <= {max(abs(d.q_error)):.2e} rad, |qdot err| <= {max(abs(d.qdot_error)):.2e} rad/s)",
        f"    ball vs site      {_norm(d.grip_shift) * mm:.4f} mm "
        f"(position {_norm(d.ball_position_error) * 1e6:.3f} um, velocity {_norm(d.ball_velocity_error) * mm:.4f} mm/s)",
        f"    flight            {_norm(d.flight_shift) * mm:.2e} mm",
        _torque_line(report),
        "  time                " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in report.timings.items()),
    ]
    return "\n".join(lines)


def _torque_line(report: ValidationReport) -> str:
    tq = report.torques
    line = f"  peak torque         {fmt_vec(tq.peak_torque, '{:.1f}')} N m, power {fmt_vec(tq.peak_power, '{:.0f}')} W"
    if tq.torque_limit is None:
        return line + " (the model gives no torque limits)"
    verdict = "within" if tq.within_limits else "EXCEEDS"
    line += f"\n  torque limits       {fmt_vec(tq.torque_limit, '{:.0f}')} N m: {verdict} ({tq.worst_ratio:.2f} x at worst)"
    if report.torque_scale is not None:
        line += f"; accel and jerk limits scaled by {report.torque_scale:.3f} to fit"
    return line


def _norm(v) -> float:
    return float(sum(float(x) ** 2 for x in v) ** 0.5)
