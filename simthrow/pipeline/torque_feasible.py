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

from simthrow.model.arm import Arm
from simthrow.simulate.dynamics import InverseDynamics, TorqueReport, torque_limits, trajectory_torques
from simthrow.errors import InfeasibleError, LimitError
from simthrow.optimize.solve import optimize, problem_for
from simthrow.optimize.solution import ThrowSolution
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


def ktop_trajectory(arm: Arm, sol: ThrowSolution) -> ThrowTrajectory:
    """The full trajectory of a KTOP solution under the limits it was solved with."""
    return plan_throw(sol.q, sol.qdot, sol.limits())


HEADROOM = 0.02
"""Share of each torque limit kept free for the tracking controller's feedback: the planned
(inverse-dynamics) torques must stay within (1 - HEADROOM) x the limit."""


def farthest_torque_feasible(arm: Arm, accel=None, jerk=None, qdot_max=None, seed: int = 0, *,
                             iterations: int = 14, min_scale: float = 1e-3,
                             headroom: float = HEADROOM) -> TorqueFeasibleThrow:
    """Largest s in [min_scale, 1] (bisection, ``iterations`` steps) whose KTOP throw under
    (s accel, s jerk) needs no more than (1 - headroom) x the actuators' torque limits."""
    if torque_limits(arm) is None:
        raise LimitError(f"arm {arm.name!r} has no actuator force ranges: no torque limits to respect")
    base = problem_for(arm, "ktop", accel=accel, jerk=jerk, qdot_max=qdot_max).limits
    inverse = InverseDynamics.for_arm(arm)
    tried = []

    def attempt(s: float):
        sol = optimize(arm, "ktop", accel=base.accel * s, jerk=None if base.jerk is None else base.jerk * s,
                       qdot_max=base.qdot_max, seed=seed)
        traj = ktop_trajectory(arm, sol)
        tq = trajectory_torques(arm, traj, inverse=inverse)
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
