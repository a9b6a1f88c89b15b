"""Flight of the released ball: the flight-model seam and its implementations."""

from simthrow.flight.balls import BALLS, POINT, SEA_LEVEL, Air, Ball, ball_named, custom_ball
from simthrow.flight.base import FlightModel, Landing, LandingGradient
from simthrow.flight.drag import DragFlight, mujoco_fluid
from simthrow.flight.vacuum import VACUUM, G, VacuumFlight

__all__ = ["Air", "BALLS", "Ball", "DragFlight", "FlightModel", "G", "Landing", "LandingGradient", "POINT",
           "SEA_LEVEL", "VACUUM", "VacuumFlight", "ball_named", "custom_ball", "mujoco_fluid"]
