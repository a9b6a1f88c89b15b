"""Stage 3, the trajectory: rest -> release -> rest with Ruckig, checked against every limit."""

from simthrow.trajectory.throw import LimitMargins, ThrowTrajectory, plan_throw

__all__ = ["LimitMargins", "ThrowTrajectory", "plan_throw"]
