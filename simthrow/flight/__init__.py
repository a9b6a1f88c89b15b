"""Flight of the released ball: the flight-model seam and its implementations."""

from simthrow.flight.base import FlightModel, Landing, LandingGradient
from simthrow.flight.vacuum import G, VACUUM, VacuumFlight

__all__ = ["FlightModel", "G", "Landing", "LandingGradient", "VACUUM", "VacuumFlight"]
