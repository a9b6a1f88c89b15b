"""The result of the optimisation stage: an optimised release state and what it achieves."""

from __future__ import annotations

import dataclasses

import numpy as np

from simthrow.io import jsonable, to_json
from simthrow.model.limits import Limits


@dataclasses.dataclass(frozen=True)
class ThrowSolution:
    """An optimised release state and what it achieves.

    distance: Dc [m]; q [rad], qdot [rad/s]: release state per chain joint; release_position [m] and
    release_velocity [m/s] of the ball centre; landing: [x, y] on z = 0 [m]; flight_time [s];
    accel [rad/s^2], jerk [rad/s^3]: per-joint limits of a KTOP (None for an RSOP, jerk None when not
    given); displacement: per-joint least displacement dq [rad] of a KTOP release. valid is False
    (distance 0, landing None) only for a single procedure trial that ended on a state that never lands.
    """

    arm: str
    problem: str
    distance: float
    q: tuple
    qdot: tuple
    release_position: tuple
    release_velocity: tuple
    landing: tuple | None
    flight_time: float | None
    joint_names: tuple
    q_min: tuple
    q_max: tuple
    qdot_max: tuple
    accel: tuple | None = None
    jerk: tuple | None = None
    displacement: tuple | None = None
    valid: bool = True
    procedure: str = "multistart"
    seed: int | None = None
    iterations: int = 0
    solve_time: float = 0.0

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def to_json(self, indent: int | None = 2) -> str:
        return to_json(self, indent)

    def limits(self) -> Limits:
        """The limits this solution was optimised under (a KTOP's include accel and jerk)."""
        return Limits(q_min=np.array(self.q_min), q_max=np.array(self.q_max), qdot_max=np.array(self.qdot_max),
                      accel=None if self.accel is None else np.array(self.accel),
                      jerk=None if self.jerk is None else np.array(self.jerk))
