"""The one place that talks to Ruckig.

simthrow needs more of Ruckig than its documented sampling API: the phases of each time-optimal
one-joint profile (durations ``t``, jerks ``j`` and phase-start states ``p``, ``v``, ``a``, plus the
brake pre-profile), which it evaluates itself, vectorised over sample times. Those are read from
``Trajectory.profiles``, which the Python binding exposes from Ruckig 0.12.1 on (0.9.2, the release
before it on PyPI, has no ``profiles``); pyproject.toml asks for that version. Every other module goes
through the functions here, so a change in Ruckig's binding is mended in one file.
"""

from __future__ import annotations

import numpy as np
import ruckig

from simthrow.errors import InfeasibleError

VMAX_SLACK = 1e-9
"""Relative slack on Ruckig's velocity limit, so that a release at exactly the speed limit is accepted."""
OK = (ruckig.Result.Working, ruckig.Result.Finished)
"""Ruckig results that mean a trajectory was found."""


def one_joint_input(p0: float, v0: float, v1: float, vmax: float, amax: float, jmax: float,
                     target_position: float | None = None) -> ruckig.InputParameter:
    """Ruckig input of one joint from (p0, v0, a=0) to (v1, a=0): position free (velocity interface)
    when ``target_position`` is None, else arriving there (position interface)."""
    inp = ruckig.InputParameter(1)
    if target_position is None:
        inp.control_interface = ruckig.ControlInterface.Velocity
    else:
        inp.target_position = [target_position]
    inp.current_position = [p0]
    inp.current_velocity = [v0]
    inp.current_acceleration = [0.0]
    inp.target_velocity = [v1]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [vmax]
    inp.max_acceleration = [amax]
    inp.max_jerk = [jmax]
    return inp


def velocity_profile(v0: float, v1: float, vmax: float, amax: float, jmax: float, p0: float):
    """One-joint time-optimal profile from (p0, v0, a=0) to (v1, a=0), position free.

    Returns (trajectory, pieces) with pieces = (durations, p, v, a, j) per phase, zero-length
    phases dropped (Ruckig's brake pre-profile included if it has one).
    """
    inp = one_joint_input(p0, v0, v1, vmax, amax, jmax)
    traj = ruckig.Trajectory(1)
    try:
        result = ruckig.Ruckig(1).calculate(inp, traj)
    except RuntimeError as exc:  # ruckig.RuckigError derives from RuntimeError
        raise InfeasibleError(f"Ruckig rejected the motion {v0} -> {v1} rad/s: "
                              f"{str(exc).strip().splitlines()[0]}") from None
    if result not in OK:
        raise InfeasibleError(f"Ruckig failed on the motion {v0} -> {v1} rad/s: {result}")
    prof = traj.profiles[0][0]
    phases = [(part.t[k], part.p[k], part.v[k], part.a[k], part.j[k])
              for part, count in ((prof.brake, 2), (prof, 7)) for k in range(count) if part.t[k] > 0.0]
    columns = np.array(phases, dtype=float).reshape(-1, 5).T  # (5, phases): durations, p, v, a, j
    return traj, tuple(columns)




def position_motion(p0: float, p1: float, v1: float, vmax: float, amax: float, jmax: float):
    """One-joint time-optimal motion from rest at p0 to (p1, v1, a=0) (position interface): the
    Ruckig trajectory, or None when Ruckig finds none."""
    inp = one_joint_input(p0, 0.0, v1, vmax, amax, jmax, target_position=p1)
    traj = ruckig.Trajectory(1)
    try:
        res = ruckig.Ruckig(1).calculate(inp, traj)
    except RuntimeError:
        return None
    return traj if res in OK else None


def lowest_position(traj) -> float:
    """Least position reached along a one-joint Ruckig trajectory."""
    return float(traj.position_extrema[0].min)


def end_position(traj) -> float:
    """Position at the end of a one-joint Ruckig trajectory."""
    return float(traj.at_time(traj.duration)[0][0])


