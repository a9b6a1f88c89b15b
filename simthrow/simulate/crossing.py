"""Where the ball centre crosses the landing plane z = 0 inside one simulation step, in air.

In vacuum the ball's path within a step is the parabola from the step-start state (RK4 integrates a
constant acceleration exactly), and :mod:`simthrow.simulate.rollout` solves that parabola. With drag
the path is not a parabola: the parabola from the step start is wrong by about a_drag h^2 / 2 (0.1 um
at 1 ms for a tennis ball at 10 m/s, growing with the step). Here the path inside the step is the
cubic Hermite interpolant of the two step ends (positions and velocities, both known to the
integrator's accuracy); its error is h^4 / 384 times the fourth derivative of the path, which for
these flights is below 1e-15 m at 1 ms and independent of what forces act, so the detected landing
converges with the integrator when the step is halved.
"""

from __future__ import annotations

import numpy as np


def _hermite(s: float, h: float, a0, v0, a1, v1):
    """Cubic Hermite value at s in [0, h] through (0, a0, v0) and (h, a1, v1) (arrays or floats)."""
    u = s / h
    h00 = (1 + 2 * u) * (1 - u) ** 2
    h10 = u * (1 - u) ** 2
    h01 = u * u * (3 - 2 * u)
    h11 = u * u * (u - 1)
    return h00 * a0 + h10 * h * v0 + h01 * a1 + h11 * h * v1


def _hermite_slope(s: float, h: float, a0, v0, a1, v1):
    u = s / h
    d00 = 6 * u * u - 6 * u
    d10 = 3 * u * u - 4 * u + 1
    d01 = -6 * u * u + 6 * u
    d11 = 3 * u * u - 2 * u
    return (d00 * a0 + d01 * a1) / h + d10 * v0 + d11 * v1


def hermite_crossing(p0, v0, p1, v1, h: float) -> tuple:
    """Time s in [0, h] [s] and (x, y) [m] where the Hermite path of one step first reaches z = 0,
    given the step-start state (p0, v0) with z0 > 0 and the step-end state (p1, v1) with z1 <= 0."""
    p0, v0, p1, v1 = (np.asarray(a, dtype=float) for a in (p0, v0, p1, v1))
    lo, hi = 0.0, h
    s = h * p0[2] / (p0[2] - p1[2]) if p0[2] > p1[2] else h
    for _ in range(100):  # safeguarded Newton on the bracket [lo, hi]
        z = _hermite(s, h, p0[2], v0[2], p1[2], v1[2])
        if z > 0:
            lo = s
        else:
            hi = s
        dz = _hermite_slope(s, h, p0[2], v0[2], p1[2], v1[2])
        step = z / dz if dz < 0 else None
        s_new = s - step if step is not None else 0.5 * (lo + hi)
        if not (lo < s_new < hi):
            s_new = 0.5 * (lo + hi)
        if abs(s_new - s) <= 1e-15 * h or hi - lo <= 1e-15 * h:
            s = s_new
            break
        s = s_new
    return s, _hermite(s, h, p0[:2], v0[:2], p1[:2], v1[:2])
