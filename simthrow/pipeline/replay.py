"""Replaying an exported throw in MuJoCo as the stream a robot would get (spec section 10).

The file's samples (:func:`simthrow.export.files.read_export`) are the commands: with the position
controller (:class:`simthrow.simulate.control.PositionControl` at the file's rate) the servo tracks
exactly those samples, held from one to the next; with computed torque the reference between
samples is the quintic Hermite through their positions, velocities and accelerations
(:class:`simthrow.export.stream.SampledTrajectory`). The weld lets go at the file's release sample.
The landing is compared with the file's planned landing.

The file must be for this arm: a file naming another arm, or whose joint names differ from the
arm's chain, is refused. A model whose actuators are position servos is replayed as it is with
the position controller; for computed torque its actuators are swapped for motors on a copy
(:func:`simthrow.simulate.control.with_motors`) and the report says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simthrow.errors import InputError
from simthrow.export.files import LoadedThrow
from simthrow.export.stream import SampledTrajectory
from simthrow.io import jsonable
from simthrow.model.arm import Arm
from simthrow.simulate.control import PositionControl, with_motors
from simthrow.simulate.rollout import Rollout, simulate

CONTROLLERS = ("computed-torque", "position")
"""Controllers a replay (and validate) can run."""


@dataclass(frozen=True, eq=False)
class ReplayReport:
    """A replayed export: arm; controller ("computed-torque" or "position") and its settings;
    planned_landing (2,) [m] from the file; landing (2,) [m] simulated; landing_error [m];
    max_tracking_error [rad]: largest |q - q_cmd| at the samples up to the release;
    release_q_error [rad] (n,): simulated minus commanded joints at the release; notes: what
    simthrow changed (swapped actuators); rollout."""

    arm: str
    controller: str
    settings: dict
    planned_landing: np.ndarray | None
    landing: np.ndarray
    landing_error: float | None
    max_tracking_error: float
    release_q_error: np.ndarray
    notes: tuple
    rollout: Rollout

    def to_dict(self) -> dict:
        r = self.rollout
        return jsonable({
            "arm": self.arm, "controller": {"name": self.controller, **self.settings},
            "planned_landing": self.planned_landing,
            "simulated": {"landing": self.landing, "distance": float(np.linalg.norm(self.landing)),
                          "release_time": r.release_time, "release_position": r.ball_release_position,
                          "release_velocity": r.ball_release_velocity, "timestep": r.timestep},
            "landing_error": self.landing_error,
            "tracking": {"max_abs_q_error": self.max_tracking_error, "release_q_error": self.release_q_error},
            "notes": list(self.notes)})


def check_match(loaded: LoadedThrow, arm: Arm, arm_given: bool) -> None:
    """Refuse a file for another arm or with other joint names (InputError)."""
    if arm_given and loaded.arm is not None and loaded.arm != arm.name:
        raise InputError(f"the file is for arm {loaded.arm!r}, not {arm.name!r}")
    if tuple(loaded.joint_names) != tuple(arm.joint_names):
        raise InputError(f"the file's joints ({', '.join(loaded.joint_names)}) do not match arm {arm.name!r}'s "
                         f"chain ({', '.join(arm.joint_names)})")


def replay(loaded: LoadedThrow, arm: Arm, controller: str = "position", *, arm_given: bool = True,
           control: PositionControl | None = None) -> ReplayReport:
    """Run an exported throw on ``arm`` (see the module docstring)."""
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller {controller!r}; use one of {', '.join(CONTROLLERS)}")
    check_match(loaded, arm, arm_given)
    notes = []
    stream = loaded.stream()
    trajectory = SampledTrajectory(stream)
    if controller == "computed-torque":
        arm, swapped = with_motors(arm)
        if swapped:
            notes.append(f"actuators {', '.join(swapped)} are not motors: computed torque ran on a copy of the "
                         "model with motors in their place (gear and force range kept)")
        rollout = simulate(arm, trajectory)
        settings = {}
    else:
        control = control or PositionControl(rate=loaded.rate)
        if control.rate != loaded.rate:
            raise InputError(f"the file is sampled at {loaded.rate:g} Hz, the controller runs at {control.rate:g} Hz")
        rollout = simulate(arm, trajectory, controller=control, stream=stream)
        settings = control.to_dict()
        settings.pop("controller")
    from simthrow.simulate.control import measured_at_samples

    q, _ = measured_at_samples(rollout, stream)
    k = stream.release_index
    landing = rollout.landing_point
    planned = loaded.planned_landing
    return ReplayReport(
        arm=arm.name, controller=controller, settings=settings, planned_landing=planned, landing=landing,
        landing_error=None if planned is None else float(np.linalg.norm(landing - planned)),
        max_tracking_error=float(np.max(np.abs(q[:k + 1] - stream.positions[:k + 1]))),
        release_q_error=rollout.release_q - stream.positions[k], notes=tuple(notes), rollout=rollout)
