"""Ballistics of a point mass released at p0 with velocity v, no drag (spec section 1).

The landing plane is z = 0. Every function is vectorised: positions and velocities are arrays of
shape (..., 3) [m], [m/s]; results drop the last axis. Gradients are exact (analytic).
"""

from __future__ import annotations

import numpy as np

G = 9.81
"""Gravitational acceleration [m/s^2] (spec section 1)."""


def simple_distance(v, g: float = G):
    """Eq. 1: ``Ds = |2 vx vz / g|``, launch from the origin, valid for vz >= 0. v: (..., 3)."""
    v = np.asarray(v, dtype=float)
    return np.abs(2.0 * v[..., 0] * v[..., 2] / g)


def reach_discriminant(p, v, g: float = G):
    """``vz^2 + 2 g z0`` [m^2/s^2]: non-negative exactly when the point reaches z = 0 (Eq. 13)."""
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    return v[..., 2] ** 2 + 2.0 * g * p[..., 2]


def flight_time(p, v, g: float = G):
    """Eq. 7: ``tau = (vz + sqrt(vz^2 + 2 g z0)) / g`` [s]; NaN where z = 0 is never reached."""
    disc = reach_discriminant(p, v, g)
    with np.errstate(invalid="ignore"):
        return (np.asarray(v, dtype=float)[..., 2] + np.sqrt(np.where(disc >= 0, disc, np.nan))) / g


def landing_point(p, v, g: float = G):
    """Eq. 6: landing point ``(x0 + vx tau, y0 + vy tau)`` on z = 0, shape (..., 2) [m]."""
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    tau = flight_time(p, v, g)[..., None]
    return p[..., :2] + v[..., :2] * tau


def distance(p, v, g: float = G):
    """Dc, spatial (Eq. 6, 7): Euclidean norm of the landing point [m]; NaN where unreachable."""
    return np.linalg.norm(landing_point(p, v, g), axis=-1)


def distance_planar(p, v, g: float = G):
    """Dc, planar (Eq. 2): ``|x0 + (vx/g)(vz + sqrt(vz^2 + 2 g z0))|`` [m]; NaN where unreachable."""
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    return np.abs(p[..., 0] + v[..., 0] * flight_time(p, v, g))


def objective(p, v, kind: str = "eq12", g: float = G):
    """Throw objective to maximise and its exact gradients.

    kind "eq11": Dc where the throw reaches z = 0, else 0 (flat there).
    kind "eq12": Dc where it reaches z = 0, else the apex height ``z0 + vz^2 / (2 g)`` (negative there).
    Returns (f, df_dp, df_dv) with shapes (...,), (..., 3), (..., 3). At a landing point at the
    origin the norm is not differentiable; the gradient there is taken as zero.
    """
    if kind not in ("eq11", "eq12"):
        raise ValueError(f"unknown objective {kind!r}: use 'eq11' or 'eq12'")
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    x0, y0, z0 = p[..., 0], p[..., 1], p[..., 2]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    disc = vz * vz + 2.0 * g * z0
    ok = disc >= 0
    root = np.sqrt(np.where(ok, disc, 1.0))
    tau = (vz + root) / g
    dx = x0 + vx * tau
    dy = y0 + vy * tau
    dist = np.hypot(dx, dy)
    safe = np.where(dist > 0, dist, 1.0)
    ux = np.where(dist > 0, dx / safe, 0.0)
    uy = np.where(dist > 0, dy / safe, 0.0)
    # d tau / d vz = (1 + vz / root) / g ; d tau / d z0 = 1 / root (unbounded where the apex just
    # touches the plane, root = 0; the gradient there is taken as zero like the compiled kernel's)
    pos = root > 0
    safe_root = np.where(pos, root, 1.0)
    dtau_dvz = np.where(pos, (1.0 + vz / safe_root) / g, 0.0)
    dtau_dz0 = np.where(pos, 1.0 / safe_root, 0.0)
    s = ux * vx + uy * vy  # d dist / d tau
    zero = np.zeros_like(dist)
    df_dp_ok = np.stack([ux, uy, s * dtau_dz0], axis=-1)
    df_dv_ok = np.stack([ux * tau, uy * tau, s * dtau_dvz], axis=-1)
    if kind == "eq11":
        f = np.where(ok, dist, 0.0)
        df_dp_bad = np.zeros_like(df_dp_ok)
        df_dv_bad = np.zeros_like(df_dv_ok)
    else:
        f = np.where(ok, dist, z0 + vz * vz / (2.0 * g))
        df_dp_bad = np.stack([zero, zero, np.ones_like(dist)], axis=-1)
        df_dv_bad = np.stack([zero, zero, vz / g], axis=-1)
    okk = ok[..., None]
    return f, np.where(okk, df_dp_ok, df_dp_bad), np.where(okk, df_dv_ok, df_dv_bad)


def reach_constraint(p, v, g: float = G):
    """Eq. 13 as ``c >= 0`` with ``c = vz^2 + 2 g z0``; returns (c, dc_dp, dc_dv)."""
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    c = reach_discriminant(p, v, g)
    zeros = np.zeros(c.shape)
    dc_dp = np.stack([zeros, zeros, np.full(c.shape, 2.0 * g)], axis=-1)
    dc_dv = np.stack([zeros, zeros, 2.0 * v[..., 2]], axis=-1)
    return c, dc_dp, dc_dv


class VacuumFlight:
    """The point mass in vacuum of spec section 1 as a :class:`simthrow.flight.base.FlightModel`:
    closed-form landing (Eq. 6, 7), exact gradients, spin ignored."""

    name = "vacuum"

    def __init__(self, g: float = G):
        self._g = float(g)

    @property
    def gravity(self) -> float:
        return self._g

    def landing(self, p, v, w=None):
        from simthrow.flight.base import Landing

        p = np.asarray(p, dtype=float)
        v = np.asarray(v, dtype=float)
        tau = flight_time(p, v, self._g)
        valid = np.isfinite(tau) & (tau >= 0)
        tau = np.where(valid, tau, np.nan)
        return Landing(point=p[..., :2] + v[..., :2] * tau[..., None], time=tau, valid=valid)

    def landing_gradient(self, p, v, w=None):
        from simthrow.flight.base import LandingGradient

        p = np.asarray(p, dtype=float).reshape(3)
        v = np.asarray(v, dtype=float).reshape(3)
        disc = float(reach_discriminant(p, v, self._g))
        if disc < 0:
            nan = np.full((2, 3), np.nan)
            return LandingGradient(np.full(2, np.nan), float("nan"), nan, nan.copy(), np.zeros((2, 3)))
        root = np.sqrt(disc)
        tau = (v[2] + root) / self._g
        dtau_dz0 = 1.0 / root if root > 0 else np.inf
        dtau_dvz = (1.0 + v[2] / root) / self._g if root > 0 else np.inf
        d_dp = np.zeros((2, 3))
        d_dv = np.zeros((2, 3))
        d_dp[0, 0] = d_dp[1, 1] = 1.0
        d_dp[:, 2] = v[:2] * dtau_dz0
        d_dv[0, 0] = d_dv[1, 1] = tau
        d_dv[:, 2] = v[:2] * dtau_dvz
        return LandingGradient(p[:2] + v[:2] * tau, float(tau), d_dp, d_dv, np.zeros((2, 3)))

    def path(self, p, v, w, times) -> np.ndarray:
        t = np.asarray(times, dtype=float)[:, None]
        gvec = np.array([0.0, 0.0, -self._g])
        return np.asarray(p, dtype=float) + np.asarray(v, dtype=float) * t + 0.5 * gvec * t * t

    def to_dict(self) -> dict:
        return {"model": self.name, "gravity": self._g}


VACUUM = VacuumFlight()
"""The study's flight model: a point mass in vacuum under g = 9.81 m/s^2 (the default everywhere)."""
