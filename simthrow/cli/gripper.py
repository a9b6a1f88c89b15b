"""``--gripper weld|fingers|cup`` and the finger gripper's settings (docs/gripper.md)."""

from __future__ import annotations

import argparse

from simthrow.cli.common import MAX_RELEASE_TIME, CliError, fmt_vec, number_in

grip_force = number_in(0.0, 1e4, "N", low_open=True, why="ten times a Robotiq 2F-140's largest force")
"""--grip-force [N]: each pad's squeeze, positive."""
open_speed = number_in(0.0, 10.0, "m/s", low_open=True, why="sixty times a Robotiq 2F-85's fastest opening")
"""--open-speed [m/s]: the rate at which the gap between the pads grows, positive."""
gripper_latency = number_in(0.0, MAX_RELEASE_TIME, "s", why="grippers start to open within 10-100 ms")
"""--gripper-latency [s]: from the open command to the start of the motion."""
friction = number_in(0.0, 10.0, low_open=True, why="rubber on glass is about 1")
"""--friction: the ball-pad Coulomb coefficient, positive."""
gripper_jitter = number_in(0.0, MAX_RELEASE_TIME, "s", why="grippers start to open within 10-100 ms")
"""--gripper-jitter [s]: the standard deviation of the fingers' latency from throw to throw."""

FINGER_OPTIONS = ("grip_force", "open_speed", "gripper_latency", "friction", "gripper_jitter")


def add_gripper_options(parser: argparse.ArgumentParser, *, jitter: bool = False) -> None:
    """--gripper, --grip-force, --open-speed, --gripper-latency, --friction; with ``jitter`` (a
    command of many throws) also --gripper-jitter."""
    from simthrow.cli.choices import DEFAULT_FINGERS, GRIPPER_MECHANISMS

    group = parser.add_argument_group("gripper")
    group.add_argument("--gripper", choices=GRIPPER_MECHANISMS, default="weld",
                       help="how the ball is let go: the weld switched off at the planned instant (default), "
                       f"two fingers ({DEFAULT_FINGERS}) opened on the command at that instant, or an open cup "
                       "the ball leaves by itself; the release is then measured in the simulation")
    group.add_argument("--grip-force", type=grip_force, metavar="N",
                       help="each finger's squeeze on the ball [N] (default the datasheet's largest)")
    group.add_argument("--open-speed", type=open_speed, metavar="M/S",
                       help="rate at which the fingers' gap grows [m/s] (default the datasheet's fastest)")
    group.add_argument("--gripper-latency", type=gripper_latency, metavar="S",
                       help="from the open command to the start of the fingers' motion [s] (default 0)")
    group.add_argument("--friction", type=friction, metavar="MU",
                       help="Coulomb friction of the ball on the pads (default 1)")
    if jitter:
        group.add_argument("--gripper-jitter", type=gripper_jitter, metavar="S",
                           help="standard deviation of the fingers' latency from throw to throw [s] (a normal "
                           "draw per throw, the latency clipped at >= 0; default 0)")


def gripper_from_args(args):
    """The GripperChoice of the parsed options; CliError for finger settings without the fingers."""
    from simthrow.model.gripper import DEFAULT_FINGERS, GripperChoice, gripper

    given = [name for name in FINGER_OPTIONS if getattr(args, name, None) is not None]
    if args.gripper != "fingers":
        if given:
            flags = ", ".join("--" + name.replace("_", "-") for name in given)
            raise CliError(f"{flags} {'goes' if len(given) == 1 else 'go'} with --gripper fingers, "
                           f"not with --gripper {args.gripper}")
        return GripperChoice(args.gripper)
    return GripperChoice("fingers", gripper(DEFAULT_FINGERS, grip_force=args.grip_force,
                                            open_speed=args.open_speed, latency=args.gripper_latency,
                                            friction=args.friction,
                                            jitter=getattr(args, "gripper_jitter", None)))


def release_lines(state, rollout, name: str = "") -> list:
    """The release measured in a gripper's rollout: the command, the contact loss, the ball at the
    loss and, when the gripper caught the ball again, when (``state`` the rollout's
    :class:`simthrow.simulate.grasp.ReleaseState`; ``name`` the fingers' catalogue name)."""
    st = state
    lines = [f"  gripper             {st.mechanism}{' ' + name if name else ''}: command at {st.command_time:.4f} s, "
             f"contact lost at {st.contact_loss_time:.4f} s "
             f"({(st.contact_loss_time - st.command_time) * 1e3:+.1f} ms), slip before the command "
             f"{st.slip * 1e3:.3f} mm",
             f"    at contact loss   ball {fmt_vec(st.ball_velocity, '{:+.4f}')} m/s, ball - hand "
             f"{fmt_vec(st.velocity_difference * 1e3, '{:+.1f}')} mm/s "
             f"({fmt_vec(st.velocity_difference_at_estimate * 1e3, '{:+.1f}')} mm/s at the estimated loss, "
             f"{st.contact_loss_estimate:.4f} s), spin {fmt_vec(st.ball_angular_velocity, '{:+.2f}')} rad/s"]
    if rollout is not None and rollout.recontacts:
        times = ", ".join(f"{t:.4f}" for t in rollout.recontacts)
        lines.append(f"    caught again      the gripper touched the ball again at {times} s after losing it at "
                     f"{rollout.first_contact_loss:.4f} s: the release that flies is the last loss")
    return lines
