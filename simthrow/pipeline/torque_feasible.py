"""The farthest throw whose whole trajectory stays within the actuators' torque limits.

The KTOP optimum under the arm's acceleration and jerk limits may ask for more torque than the
motors have. This search scales the acceleration and jerk limits of every joint by one factor
s in (0, 1], solves the KTOP at each s and computes the joint torques of its full trajectory by
inverse dynamics (:mod:`simthrow.simulate.dynamics`); bisection finds the largest s whose trajectory is
within the torque limits. Gentler limits mean a farther-from-limits trajectory but a shorter throw,
so the result is the farthest torque-feasible throw of that family (not a proof of the global
torque-constrained optimum, which would need torque constraints inside the trajectory problem).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simthrow.errors import InfeasibleError, LimitError
from simthrow.flight import VACUUM, FlightModel
from simthrow.model.arm import Arm
from simthrow.model.limits import LimitOverrides, Limits
from simthrow.model.scene import ThrowScene
from simthrow.optimize.solution import ThrowSolution
from simthrow.optimize.solve import optimize
from simthrow.simulate.dynamics import InverseDynamics, TorqueReport, torque_limits, trajectory_torques
from simthrow.trajectory.throw import ThrowTrajectory, plan_throw


@dataclass(frozen=True)
class TorqueFeasibleThrow:
    """solution: the KTOP optimum at the scaled limits; scale: the factor s on accel and jerk;
    trajectory, torques: its planned trajectory and inverse-dynamics torques; tried: (s, worst
    torque ratio, distance) of every step of the search."""

    solution: ThrowSolution
    scale: float
    trajectory: ThrowTrajectory
    torques: TorqueReport
    tried: tuple

    def to_dict(self) -> dict:
        return {"scale": self.scale, "solution": self.solution.to_dict(), "torques": self.torques.to_dict(),
                "search": [{"scale": s, "worst_torque_ratio": r, "distance": d} for s, r, d in self.tried]}


HEADROOM = 0.02
"""Share of each torque limit kept free for the tracking controller's feedback: the planned
(inverse-dynamics) torques must stay within (1 - HEADROOM) x the limit."""


def farthest_torque_feasible(arm: Arm, base: Limits, seed: int = 0, *,
                             iterations: int = 14, min_scale: float = 1e-3,
                             headroom: float = HEADROOM, scene: ThrowScene | None = None,
                             flight: FlightModel = VACUUM) -> TorqueFeasibleThrow:
    """Largest s in [min_scale, 1] (bisection, ``iterations`` steps) whose KTOP throw under the
    limits ``base`` with (s accel, s jerk) needs no more than (1 - headroom) x the actuators' torque
    limits. ``base`` must have an acceleration limit (the resolved limits of a planned throw).
    ``scene``: the arm's throwing scene for the inverse dynamics (built here when None); flight: the
    flight model the KTOP maximises the distance in."""
    if torque_limits(arm) is None:
        raise LimitError(f"arm {arm.name!r} has no actuator force ranges: no torque limits to respect")
    if base.accel is None:
        raise LimitError("the torque-feasible search needs an acceleration limit to scale")
    inverse = InverseDynamics(scene) if scene is not None else InverseDynamics.for_arm(arm)
    tried = []

    def attempt(s: float):
        sol = optimize(arm, "ktop", limits=LimitOverrides.scaled(s, base), seed=seed, flight=flight)
        traj = plan_throw(sol.q, sol.qdot, sol.limits)
        tq = trajectory_torques(arm, traj, inverse=inverse)
        assert tq.worst_ratio is not None  # the arm has torque limits (checked above)
        tried.append((float(s), tq.worst_ratio, sol.distance))
        return sol, traj, tq, tq.worst_ratio <= 1.0 - headroom

    best = None
    sol, traj, tq, ok = attempt(1.0)
    if ok:
        best = (1.0, sol, traj, tq)
    else:
        lo, hi = min_scale, 1.0
        sol, traj, tq, ok = attempt(lo)
        if not ok:
            raise InfeasibleError(f"even at {min_scale:g} x the acceleration and jerk limits, arm {arm.name!r} needs "
                                  f"{tq.worst_ratio:.2f} x its torque limits (gravity or speed alone exceed them)")
        best = (lo, sol, traj, tq)
        for _ in range(iterations):
            mid = np.sqrt(lo * hi)  # geometric: the scale spans decades
            sol, traj, tq, ok = attempt(mid)
            if ok:
                lo = mid
                if sol.distance >= best[1].distance - 1e-9:  # ties: the larger scale, a quicker throw
                    best = (float(mid), sol, traj, tq)
            else:
                hi = mid
    s, sol, traj, tq = best
    return TorqueFeasibleThrow(solution=sol, scale=float(s), trajectory=traj, torques=tq, tried=tuple(tried))
