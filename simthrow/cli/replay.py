"""``simthrow replay``: run an exported throw file in MuJoCo as the stream a robot would get, and
compare where the ball lands with the file's planned landing."""

from __future__ import annotations

from simthrow.cli.common import CliError, fmt_vec
from simthrow.cli.video import add_video_options, video_kwargs, video_path
from simthrow.io import to_json


def add_parser(sub) -> None:
    from simthrow.export.files import FORMATS
    from simthrow.model.arm import BUILTIN_ARMS
    from simthrow.pipeline.replay import CONTROLLERS

    p = sub.add_parser("replay", help="run an exported throw file in MuJoCo and compare the landing",
                       description="Read a file written by 'simthrow plan' "
                       f"({', '.join(FORMATS)}), run it in MuJoCo as the command stream a robot would get, "
                       "and report where the ball lands against the file's planned landing. A file for "
                       "another arm, or with other joint names, is refused.")
    p.add_argument("file", metavar="FILE", help="the exported throw")
    group = p.add_argument_group("arm (default: the arm the file names)")
    group.add_argument("--arm", help=f"a shipped arm ({', '.join(BUILTIN_ARMS)}, ur5e, panda)")
    group.add_argument("--model", metavar="PATH", help="your own MJCF arm")
    group.add_argument("--site", metavar="NAME", help="end-effector site of --model")
    group.add_argument("--limits", metavar="FILE", help="limit side file for --model")
    p.add_argument("--controller", choices=CONTROLLERS, default="position",
                   help="the robot's joint position servo at the file's rate (default), or computed torque")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_video_options(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from simthrow.export.files import read_export
    from simthrow.model.arm import Arm
    from simthrow.pipeline.replay import replay
    from simthrow.render.overlay import summary_lines
    from simthrow.render.video import render_throw

    loaded = read_export(args.file)
    if args.model and args.arm:
        raise CliError("give either --arm or --model, not both")
    if args.model:
        arm = Arm.from_file(args.model, site=args.site, limits_file=args.limits)
    elif args.site or args.limits:
        raise CliError("--site and --limits go with --model")
    elif args.arm:
        arm = Arm.builtin(args.arm)
    elif loaded.arm:
        arm = Arm.builtin(loaded.arm)
    else:
        raise CliError("the file does not name its arm; give --arm or --model")
    video = video_path(args, arm.model)
    report = replay(loaded, arm, args.controller, arm_given=bool(args.arm or args.model))
    info = None
    if video is not None:
        r = report.rollout
        last = min(len(r.times), r.landing_index + 2)
        info = render_throw(r.model, r.times[:last], r.qpos[:last], video, release_time=r.release_time,
                            planned_landing=report.planned_landing, simulated_landing=report.landing,
                            overlay=summary_lines(report.arm, report.planned_landing, report.landing),
                            **video_kwargs(args))
    if args.json:
        out = report.to_dict()
        if info is not None:
            out["video"] = info.to_dict()
        print(to_json(out))
        return 0
    err = ("n/a (the file has no planned landing)" if report.landing_error is None
           else f"{report.landing_error * 1e3:.3f} mm")
    lines = [f"replay {args.file} on arm {report.arm!r} ({report.controller}"
             + (f" at {loaded.rate:g} Hz" if report.controller == "position" else "") + ")",
             "  planned landing     "
             f"{fmt_vec(report.planned_landing) if report.planned_landing is not None else 'n/a'} m",
             f"  simulated landing   {fmt_vec(report.landing)} m",
             f"  landing error       {err}",
             f"  tracking            max |q err| {report.max_tracking_error:.2e} rad up to the release"]
    lines += [f"  note                {n}" for n in report.notes]
    if info is not None:
        lines.append(f"  video               {info.path} ({info.frames} frames)")
    print("\n".join(lines))
    return 0
