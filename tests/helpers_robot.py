"""A planned throw for the tests of release timing, robustness, export, control and replay."""

from simthrow.model.limits import LimitOverrides
from simthrow.pipeline import ThrowConfig, plan


def planned_throw(arm, accel=None, jerk=None, velocity=None, seed: int = 0):
    """(arm, KTOP solution, trajectory) of the farthest throw, planned as ``simthrow validate`` does."""
    planned = plan(arm, ThrowConfig(limits=LimitOverrides(velocity=velocity, accel=accel, jerk=jerk), seed=seed))
    return arm, planned.solution, planned.trajectory
