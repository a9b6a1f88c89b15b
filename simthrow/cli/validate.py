"""``simthrow validate``: optimise a KTOP throw, plan it with Ruckig, simulate it in MuJoCo and compare
the simulated landing with the analytic one."""

from __future__ import annotations

from typing import TYPE_CHECKING

from simthrow.cli.baseline_options import add_baseline_options, save_baseline
from simthrow.cli.common import (
    DEFAULT_TOLERANCE_MM,
    INTEGRATORS,
    add_air_options,
    add_arm_options,
    add_planned_limit_options,
    arm_from_args,
    flight_from_args,
    fmt_vec,
    limits_from_args,
    timestep_option,
    tolerance_mm,
)
from simthrow.cli.gripper import add_gripper_options, gripper_from_args, release_lines
from simthrow.cli.robot import add_controller_options, add_release_options, controller_from_args, release_from_args
from simthrow.cli.video import add_video_options, video_options

if TYPE_CHECKING:
    from simthrow.pipeline import ThrowConfig, ValidationReport


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="simulate the farthest KTOP throw in MuJoCo and compare the landing with Dc",
                       description="Optimise the KTOP release state, build the Ruckig trajectory through it "
                       "(checked against every limit), execute it in MuJoCo with the ball in the weld until "
                       "the release, and report where the ball lands against the predicted landing point. "
                       "Exit code 0: the landing is within the tolerance and the trajectory within its limits; "
                       "1: it is not; 2: bad input.")
    add_arm_options(p)
    add_planned_limit_options(p)
    add_air_options(p)
    add_video_options(p)
    p.add_argument("--torque-feasible", action="store_true",
                   help="scale the acceleration and jerk limits down until the whole trajectory needs no "
                   "more torque than the actuators' force ranges allow, then validate that throw")
    p.add_argument("--tolerance", type=tolerance_mm, default=DEFAULT_TOLERANCE_MM, metavar="MM",
                   help=f"largest landing error that passes [mm] (default {DEFAULT_TOLERANCE_MM:g})")
    sim = p.add_argument_group("simulation")
    sim.add_argument("--timestep", type=timestep_option, metavar="DT",
                     help="simulate with this timestep [s], or 'model' for the model's own (default 0.001)")
    sim.add_argument("--integrator", choices=[*INTEGRATORS, "model"], type=str.lower,
                     help="simulate with this integrator, or 'model' for the model's own (default rk4: free "
                     "flight is exact with it)")
    add_release_options(p)
    add_gripper_options(p)
    add_controller_options(p)
    add_baseline_options(p)
    p.set_defaults(run=main)


def config_from_args(args) -> ThrowConfig:
    """The ThrowConfig of validate's options (every value checked by the library)."""
    from simthrow.pipeline import ThrowConfig

    ball, flight = flight_from_args(args)
    return ThrowConfig(limits=limits_from_args(args), seed=args.seed, timestep=args.timestep,
                       integrator=args.integrator, torque_feasible=args.torque_feasible,
                       tolerance=args.tolerance * 1e-3, video=video_options(args), flight=flight, ball=ball,
                       release=release_from_args(args), controller=controller_from_args(args),
                       gripper=gripper_from_args(args))


def main(args) -> int:
    from simthrow.io import to_json
    from simthrow.pipeline import run

    arm = arm_from_args(args)
    report = run(arm, config_from_args(args))
    save_baseline(args, report.to_dict())
    print(to_json(report.to_dict()) if args.json else summary(report))
    return 0 if report.passed else 1


def _verdict_line(report: ValidationReport) -> str:
    failed = report.verdict.failed()
    return ("  verdict             " + ("PASSED" if not failed else "FAILED: " + "; ".join(
        f"{c.name} {c.value:.4g} {c.unit} (bound {c.bound:g})" for c in failed))
        + f" (landing error bound {report.tolerance * 1e3:g} mm)")


def _check_lines(report: ValidationReport) -> list:
    """The reason of every failed check, and the floor clearance."""
    lines = []
    plan = report.plan
    if plan is not None and plan.clearance is not None:
        c = plan.clearance
        lines.append(f"  floor clearance     {c.least * 1e3:+.1f} mm above z = {c.floor:g} m (lowest: {c.body} at "
                     f"t = {c.time:.3f} s)")
    lines += [f"  failed check        {c.name}: {c.what}" for c in report.verdict.failed()
              if c.name not in ("landing_error", "trajectory_margin")]
    return lines


def summary(report: ValidationReport) -> str:
    """A readable multi-line summary of a validation."""
    from simthrow.flight import DragFlight

    sol, r, d, m = report.planned, report.rollout, report.decomposition, report.margins
    if r is None or d is None or report.landing is None:
        return "\n".join([
            f"validate arm {report.arm!r}: the simulation ended without a landing",
            f"  planned distance    {sol.distance:.4f} m, landing {fmt_vec(sol.landing)} m",
            *_robot_lines(report), _torque_line(report), *_check_lines(report), _verdict_line(report)])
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
        f"(position {_norm(d.ball_position_error) * 1e6:.3f} um, "
        f"velocity {_norm(d.ball_velocity_error) * mm:.4f} mm/s)",
        f"    flight            {_norm(d.flight_shift) * mm:.2e} mm",
    ]
    if isinstance(report.flight, DragFlight):  # report.in_air
        fl, w = report.flight, report.release_angular_velocity
        lines[1:1] = [f"  flight model        {fl.name}: ball {fl.ball.name} ({fl.ball.mass * 1e3:g} g, r "
                      f"{fl.ball.radius * 1e3:g} mm, C_d {fl.ball.drag_coefficient:g}), air {fl.air.density:g} kg/m^3, "
                      f"{fl.air.viscosity:g} Pa s; in vacuum the planned release would land at "
                      f"{report.vacuum_distance:.4f} m"]
        lines += [f"  air                 {_norm(d.air_shift) * mm:.1f} mm (simulated landing against the vacuum "
                  f"landing of the ball's release state); ball spin at release {fmt_vec(w, '{:+.3f}')} rad/s"]
    lines += gripper_lines(report)
    lines += [
        *_robot_lines(report),
        _torque_line(report),
        "  time                " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in report.timings.items()),
    ]
    if report.video is not None:
        info = report.video
        lines.append(f"  video               {info.path} ({info.frames} frames {info.width}x{info.height} at "
                     f"{info.fps:g} frame/s, rendered in {info.render_seconds:.1f} s)")
    lines += _check_lines(report)
    lines.append(_verdict_line(report))
    return "\n".join(lines)


def gripper_lines(report: ValidationReport) -> list:
    """The release by the fingers or the cup, measured, beside the weld's landing."""
    st = report.gripper_release
    if st is None or report.landing is None:
        return []
    g = report.gripper or {}
    lines = release_lines(st, report.rollout, g.get("fingers", {}).get("name", ""))
    pred = g.get("prediction")
    if pred is not None:
        lines.append(f"    predicted         contact loss at {pred['contact_loss_time']:.4f} s, "
                     f"slip before the command {pred['slip'] * 1e3:.3f} mm, ball - hand "
                     f"{fmt_vec([x * 1e3 for x in pred['velocity_difference']], '{:+.1f}')} mm/s, landing "
                     f"{pred['landing_error'] * 1e3:.1f} mm from MuJoCo's")
    c = report.compensation
    if c is not None:
        lines.append(f"    compensated       command {c['command_lead'] * 1e3:.2f} ms early; aimed at "
                     f"{fmt_vec(c['aim_point'])} m to land on {fmt_vec(c['target'])} m: miss "
                     + " -> ".join(f"{s['miss'] * 1e3:.3g}" for s in c["steps"]) + f" mm ({c['stopped']})")
    if report.weld_landing is not None:
        shift = sum(float(x) ** 2 for x in report.landing - report.weld_landing) ** 0.5
        against = "the target" if c is not None else "the planned landing"
        lines.append(f"    weld at the plan  landing {fmt_vec(report.weld_landing)} m; the ball released by the "
                     f"{st.mechanism} lands {shift * 1e3:.1f} mm from it (the landing error is against {against}: "
                     "the release is measured, not the planned one)")
    return lines


def _robot_lines(report: ValidationReport) -> list:
    """Release timing and controller lines, where they are not the ideal defaults."""
    lines = []
    e = report.release
    if report.gripper_release is not None:
        e = None  # said by the gripper's lines
    if e is not None and (e.latency or e.jitter or e.actual_release_time != e.planned_release_time):
        lines.append(f"  release             command at {e.command_time:.4f} s, "
                     f"let go at {e.actual_release_time:.4f} s "
                     f"({(e.actual_release_time - e.planned_release_time) * 1e3:+.2f} ms; "
                     f"latency {e.latency * 1e3:g} ms"
                     f"{', compensated' if e.compensated else ''}, jitter {e.jitter * 1e3:g} ms)")
    errs = report.release_landing_errors
    if errs is not None and report.gripper_release is not None:
        lines.append(f"  compensation        landing error {errs[True] * 1e3:.4f} mm with the command early by the "
                     f"predicted delay{' and the throw aimed again' if report.compensation else ''}, "
                     f"{errs[False] * 1e3:.1f} mm with the first plan commanded at its planned instant")
    elif errs is not None:
        lines.append(f"  with latency        landing error {errs[True] * 1e3:.4f} mm with compensation, "
                     f"{errs[False] * 1e3:.1f} mm without (same jitter draw)")
    c = report.controller or {}
    if c.get("name") == "position":
        t = c["tracking"]
        lines.append(f"  controller          position servo at {c['rate']:g} Hz ({c['interpolation']}, "
                     f"{c['frequency']:g} rad/s), correction {c['correction']}: max |q err| "
                     f"{t['max_abs_q_error']:.2e} rad up to the release")
    lines += [f"  note                {n}" for n in report.notes]
    return lines


def _torque_line(report: ValidationReport) -> str:
    tq = report.torques
    line = f"  peak torque         {fmt_vec(tq.peak_torque, '{:.1f}')} N m, power {fmt_vec(tq.peak_power, '{:.0f}')} W"
    if tq.torque_limit is None:
        return line + " (the model gives no torque limits)"
    verdict = "within" if tq.within_limits else "EXCEEDS"
    line += (f"\n  torque limits       {fmt_vec(tq.torque_limit, '{:.0f}')} N m: {verdict} "
             f"({tq.worst_ratio:.2f} x at worst)")
    if report.torque_scale is not None:
        line += f"; accel and jerk limits scaled by {report.torque_scale:.3f} to fit"
    search = None if report.plan is None else report.plan.torque_search
    if search is not None:
        if search.speed_scale < 1.0:
            line += f", speed limits by {search.speed_scale:.3f}"
        names = report.planned.joint_names
        line += "\n  peak torque is      " + ", ".join(
            f"{names[i]}: {term.replace('_', ' and ')}" for i, term, _ in search.dominant)
    return line


def _norm(v) -> float:
    return float(sum(float(x) ** 2 for x in v) ** 0.5)
