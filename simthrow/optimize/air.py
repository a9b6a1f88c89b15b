"""What air does to the farthest throw: the air optimum beside the vacuum optimum flown in air.

For one arm, problem and limits, :func:`compare_with_vacuum` solves the problem twice, in vacuum (the
study's optimum) and in the given flight model, and flies the vacuum optimum's release state in that
flight model. The difference ``gain = air optimum - vacuum optimum in air`` [m] is what re-optimising
for air buys (never negative: the vacuum optimum is one of the states the air optimisation can
choose); the release summaries (speed [m/s], elevation angle above the horizontal [deg], height [m])
show how the best release changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simthrow.flight.base import FlightModel
from simthrow.io import jsonable
from simthrow.model.arm import Arm
from simthrow.model.limits import LimitOverrides
from simthrow.optimize.solution import ThrowSolution
from simthrow.optimize.solve import optimize, problem_for


def release_summary(position, velocity) -> dict:
    """speed [m/s], angle [deg] (elevation of the velocity above the horizontal), height [m]."""
    p, v = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
    return {"speed": float(np.linalg.norm(v)),
            "angle": float(math.degrees(math.atan2(v[2], math.hypot(v[0], v[1])))),
            "height": float(p[2])}


@dataclass(frozen=True)
class AirComparison:
    """The optimum in air (``air``) and in vacuum (``vacuum``), and the vacuum optimum's release state
    flown in air: ``vacuum_in_air`` [m] (its distance), ``vacuum_in_air_landing`` (2,) [m]."""

    air: ThrowSolution
    vacuum: ThrowSolution
    vacuum_in_air: float
    vacuum_in_air_landing: tuple | None

    @property
    def gain(self) -> float:
        """Air optimum minus the vacuum optimum flown in air [m]."""
        return self.air.distance - self.vacuum_in_air

    def to_dict(self) -> dict:
        """The keys the rsop/ktop JSON adds in air."""
        return jsonable({
            "vacuum_optimum_in_air": self.vacuum_in_air,
            "vacuum_optimum_in_air_landing": self.vacuum_in_air_landing,
            "vacuum_optimum": {"distance": self.vacuum.distance, "q": self.vacuum.q, "qdot": self.vacuum.qdot,
                               "release": release_summary(self.vacuum.release_position, self.vacuum.release_velocity)},
            "air_gain": self.gain,
            "release": release_summary(self.air.release_position, self.air.release_velocity),
        })


def compare_with_vacuum(arm: Arm, problem: str, flight: FlightModel, *, limits: LimitOverrides | None = None,
                        seed: int = 0, air: ThrowSolution | None = None) -> AirComparison:
    """Solve ``problem`` ("rsop" or "ktop") in vacuum and in ``flight`` (or take the air optimum
    ``air`` already solved) and fly the vacuum optimum in ``flight``."""
    vac = optimize(arm, problem, limits=limits, seed=seed)
    if air is None:
        air = optimize(arm, problem, limits=limits, seed=seed, flight=flight)
    prob = problem_for(arm, problem, limits=limits, flight=flight)
    x = np.concatenate([vac.q, vac.qdot])
    p, v, w = prob.release_states(x)
    land = flight.landing(p[0], v[0], w[0])
    point = tuple(float(c) for c in land.point) if land.valid else None
    dist = float(np.hypot(*land.point)) if land.valid else 0.0
    return AirComparison(air=air, vacuum=vac, vacuum_in_air=dist, vacuum_in_air_landing=point)
