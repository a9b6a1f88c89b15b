"""Stage 4, simulation: the MuJoCo rollout of a planned throw, and the joint torques it takes."""

from simthrow.simulate.dynamics import InverseDynamics, TorqueReport
from simthrow.simulate.rollout import Gains, Rollout, simulate

__all__ = ["Gains", "InverseDynamics", "Rollout", "TorqueReport", "simulate"]
