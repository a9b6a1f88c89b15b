"""The result of the optimisation stage: an optimised release state and what it achieves."""

from __future__ import annotations

import dataclasses
from typing import Any

from simthrow.io import jsonable, to_json
from simthrow.model.limits import Limits


@dataclasses.dataclass(frozen=True)
class ThrowSolution:
    """An optimised release state and what it achieves.

    distance: Dc [m]; q [rad], qdot [rad/s]: release state per chain joint; release_position [m] and
    release_velocity [m/s] of the ball centre; landing: [x, y] on z = 0 [m]; flight_time [s];
    limits: the limits it was solved under (a KTOP's include accel [rad/s^2] and possibly jerk
    [rad/s^3]); displacement: per-joint least displacement dq [rad] of a KTOP release. valid is False
    (distance 0, landing None) only for a single procedure trial that ended on a state that never lands.

    JSON (:meth:`to_dict`) flattens the limits into ``q_min``, ``q_max``, ``velocity``, ``accel`` and
    ``jerk`` (``accel`` and ``jerk`` null for an RSOP), with ``qdot_max`` as an alias of ``velocity``.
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
    limits: Limits
    displacement: tuple | None = None
    valid: bool = True
    procedure: str = "multistart"
    seed: int | None = None
    iterations: int = 0
    solve_time: float = 0.0

    @property
    def q_min(self) -> tuple:
        return tuple(float(x) for x in self.limits.q_min)

    @property
    def q_max(self) -> tuple:
        return tuple(float(x) for x in self.limits.q_max)

    @property
    def velocity(self) -> tuple:
        return tuple(float(x) for x in self.limits.velocity)

    @property
    def accel(self) -> tuple | None:
        return None if self.limits.accel is None else tuple(float(x) for x in self.limits.accel)

    @property
    def jerk(self) -> tuple | None:
        return None if self.limits.jerk is None else tuple(float(x) for x in self.limits.jerk)

    def to_dict(self) -> dict:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "limits":
                out.update(q_min=self.q_min, q_max=self.q_max, velocity=self.velocity, qdot_max=self.velocity,
                           accel=self.accel, jerk=self.jerk)
            else:
                out[f.name] = getattr(self, f.name)
        return jsonable(out)

    def to_json(self, indent: int | None = 2) -> str:
        return to_json(self, indent)
