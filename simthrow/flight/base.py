"""The flight-model seam: where a released ball lands.

A flight model maps a release state (position p [m], velocity v [m/s], and the ball's angular velocity
w [rad/s], which only spin-dependent models use) to the point where the ball centre reaches the
landing plane z = 0 going down. The vacuum parabola of spec section 1 (:class:`VacuumFlight`) is the
first implementation; a model with air drag and spin (spec section 7) is another. Everything
downstream (the optimiser's objective, the prediction a simulation is compared with, the timing
sensitivity of section 8, aiming) asks a flight model, never a formula of its own.

Conventions: every batch method takes arrays of shape (..., 3) and returns arrays without the last
axis (or with a last axis of 2 for landing points). A state that never reaches z = 0 has ``valid``
False, and NaN landing point and flight time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True, eq=False)
class Landing:
    """Landing of a batch of release states.

    point (..., 2) [m]: (x, y) where the ball centre reaches z = 0; time (...) [s]: flight time from
    the release; valid (...) bool: the state reaches z = 0 going down (point and time NaN where not).
    """

    point: np.ndarray
    time: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True, eq=False)
class LandingGradient:
    """Landing point of one release state and its exact derivatives.

    point (2,) [m]; time [s]; d_dp (2, 3) [m/m], d_dv (2, 3) [m per m/s], d_dw (2, 3) [m per rad/s]
    (zero for a model that ignores spin): d point / d (p, v, w).
    """

    point: np.ndarray
    time: float
    d_dp: np.ndarray
    d_dv: np.ndarray
    d_dw: np.ndarray


@runtime_checkable
class FlightModel(Protocol):
    """What the rest of simthrow needs of a flight model."""

    @property
    def name(self) -> str:
        """"vacuum", "drag" or "drag+magnus": the ``flight`` value of the JSON reports."""
        ...

    @property
    def gravity(self) -> float:
        """Gravitational acceleration [m/s^2] (acting along -z)."""
        ...

    def landing(self, p, v, w=None) -> Landing:
        """Landing of a batch of release states (see the module docstring for shapes)."""
        ...

    def landing_gradient(self, p, v, w=None) -> LandingGradient:
        """Landing point of one state (p (3,), v (3,), w (3,) or None) and its exact derivatives."""
        ...

    def path(self, p, v, w, times) -> np.ndarray:
        """Ball centre positions (len(times), 3) [m] at ``times`` [s] after the release of one state."""
        ...

    def to_dict(self) -> dict:
        """The model's parameters, for JSON reports."""
        ...
