"""Flight in air: quadratic and viscous drag, optionally Magnus lift with decaying spin (spec section 7).

Equations of motion [SI units]
------------------------------
Ball of mass m, radius r, moment of inertia I = k m r^2, in air of density rho and viscosity mu;
state y = (p, v, w): position [m], velocity [m/s], angular velocity [rad/s] (world frame):

    dp/dt = v
    dv/dt = g - (a_q |v| + a_s) v + a_m (w x v)
    dw/dt = -(b_s + b_q |w|) w

    a_q = (C_d / 2) rho pi r^2 / m        quadratic drag  F_d = -1/2 rho C_d pi r^2 |v| v
    a_s = 6 pi mu r / m                   Stokes drag     -6 pi mu r v
    a_m = C_M rho V / m                   Magnus lift     C_M rho V (w x v),  V = 4/3 pi r^3
    b_s = 8 pi mu r^3 / I                 Stokes torque   -8 pi mu r^3 w
    b_q = c_ang rho (8/15) pi r^5 / I     quadratic torque -c_ang rho 8/15 pi r^5 |w| w

This is, term by term, what MuJoCo's ellipsoid fluid model (``mj_viscousForces`` in
engine_passive.c, documented under "Fluid forces / Ellipsoid model") computes for a sphere
(semi-axes r, r, r): projected area and largest area both pi r^2 (so the "slender" terms vanish),
equivalent diameter 2 r (Stokes force 3 pi mu (2r) v, torque pi mu (2r)^3 w), largest moment
8/15 pi r^5 (quadratic angular drag with the "angular" coefficient), Magnus force
``magnus rho V (w x v)``, Kutta lift zero (its circulation is n x v with n parallel to v). MuJoCo also
adds the gyroscopic part of the added-mass force, ``rho m_v v x w`` with m_v = V/2 for a sphere
(``mj_addedMassForces``; its acceleration-dependent part is left out): a lift of -1/2 rho V (w x v)
that a spinning sphere feels even with magnus = 0. :func:`mujoco_fluid` therefore gives MuJoCo
``magnus = C_M + 1/2`` so that the net lift there is the C_M above (and 1/2 without spin lift, so that
a spinning ball feels none). Without spin lift (``magnus=False``) w is not integrated and a_m = 0.

Landing and its gradient
------------------------
No closed form: classical fixed-step RK4 (step h) until the step in which z crosses 0 going down; then the
crossing time inside that step is found by Newton's method on the length s of one RK4 step from the
step start (z(s) = 0, dz/ds taken as the ODE's vz), so the landing point carries RK4's O(h^4)
error and no interpolation error. That error scales as (h * drag rate)^4: measured against solve_ivp
(DOP853, rtol 1e-12) for throws of 7-22 m/s, the tennis ball lands within 1.5e-7 m at h = 40 ms and
the table-tennis ball (the strongest drag, a_q = 0.13 /m) within 1.3e-6 m at h = 20 ms. The default
step is therefore h = min(50 ms, 0.06 / (a_q * 30 m/s + a_s)): 50 ms for the tennis ball, baseball and
softball, 15 ms for the table-tennis ball, everywhere well inside 0.01 mm
(tests/test_flight_drag.py checks it).

Gradients: the flow is invariant under translation (no force depends on p), so d y(t) / d p0 is
(I, 0, 0). The sensitivities S = d y(t) / d (v0, w0) (9 x 6, or 6 x 3 without spin) obey the
variational equations dS/dt = (df/dy) S, integrated by the same RK4 steps as the state (RK4 of the
augmented system is exactly the derivative of the RK4 map, so the gradient is that of the computed
landing, not a finite difference). With the crossing time t* from z(t*) = 0, dt*/dy0 =
-(dz/dy0) / vz, and

    d (x, y)_land / d y0 = S_xy - (v_xy / vz) S_z        (vz < 0 at the landing).

A state that never reaches z = 0 going down (released below the plane and never rising above it,
or flying longer than 100 s) is invalid.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simthrow.errors import InputError
from simthrow.flight.balls import SEA_LEVEL, Air, Ball
from simthrow.flight.base import Landing, LandingGradient
from simthrow.flight.vacuum import G

MAX_TIME = 100.0
"""Longest flight [s] integrated before a state is declared never landing."""
MAX_STEP = 0.05
"""Longest RK4 step [s] of the landing integration."""
RATE_STEP = 0.06
"""Default step: h * (a_q * 30 m/s + a_s) at most this (and h <= MAX_STEP); see the module docstring."""

VIRTUAL_MASS_SPHERE = 0.5
"""MuJoCo's added ("virtual") mass of a sphere in units of rho V (its geom_fluid[6:9] / V)."""


# --- compiled kernels -----------------------------------------------------------------------------
# prm = (g, a_q, a_s, a_m, b_s, b_q); y = (p, v, w) (9,)

@njit(cache=True, fastmath=False)
def _deriv(y, prm, spin, out):
    g, aq, as_, am = prm[0], prm[1], prm[2], prm[3]
    vx, vy, vz = y[3], y[4], y[5]
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = aq * speed + as_
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = -c * vx
    out[4] = -c * vy
    out[5] = -g - c * vz
    if spin:
        wx, wy, wz = y[6], y[7], y[8]
        out[3] += am * (wy * vz - wz * vy)
        out[4] += am * (wz * vx - wx * vz)
        out[5] += am * (wx * vy - wy * vx)
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        d = prm[4] + prm[5] * wn
        out[6] = -d * wx
        out[7] = -d * wy
        out[8] = -d * wz
    else:
        out[6] = 0.0
        out[7] = 0.0
        out[8] = 0.0


@njit(cache=True, fastmath=False)
def _jac_mul(y, prm, spin, S, out, ns):
    """out (9, ns) = (df/dy at y) @ S without forming df/dy: rows of p are S_v; rows of v are
    (-c I - a_q v v^T / |v| + a_m [w]x) S_v - a_m [v]x S_w; rows of w are the spin decay's."""
    aq, as_, am = prm[1], prm[2], prm[3]
    vx, vy, vz = y[3], y[4], y[5]
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = aq * speed + as_
    inv = aq / speed if speed > 0.0 else 0.0
    for j in range(ns):
        sx, sy, sz = S[3, j], S[4, j], S[5, j]
        out[0, j] = sx
        out[1, j] = sy
        out[2, j] = sz
        dot = inv * (vx * sx + vy * sy + vz * sz)
        out[3, j] = -c * sx - dot * vx
        out[4, j] = -c * sy - dot * vy
        out[5, j] = -c * sz - dot * vz
    if spin:
        wx, wy, wz = y[6], y[7], y[8]
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        d = prm[4] + prm[5] * wn
        winv = prm[5] / wn if wn > 0.0 else 0.0
        for j in range(ns):
            sx, sy, sz = S[3, j], S[4, j], S[5, j]
            ox, oy, oz = S[6, j], S[7, j], S[8, j]
            # a_m (w x S_v) + a_m (S_w x v)
            out[3, j] += am * ((wy * sz - wz * sy) + (oy * vz - oz * vy))
            out[4, j] += am * ((wz * sx - wx * sz) + (oz * vx - ox * vz))
            out[5, j] += am * ((wx * sy - wy * sx) + (ox * vy - oy * vx))
            dot = winv * (wx * ox + wy * oy + wz * oz)
            out[6, j] = -d * ox - dot * wx
            out[7, j] = -d * oy - dot * wy
            out[8, j] = -d * oz - dot * wz
    else:
        for j in range(ns):
            out[6, j] = 0.0
            out[7, j] = 0.0
            out[8, j] = 0.0


@njit(cache=True, fastmath=False)
def _rk4(y, prm, spin, h, out, k1, k2, k3, k4, tmp):
    _deriv(y, prm, spin, k1)
    for i in range(9):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    _deriv(tmp, prm, spin, k2)
    for i in range(9):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    _deriv(tmp, prm, spin, k3)
    for i in range(9):
        tmp[i] = y[i] + h * k3[i]
    _deriv(tmp, prm, spin, k4)
    for i in range(9):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, fastmath=False)
def _rk4_sens(y, S, prm, spin, h, yout, Sout, ns, k1, k2, k3, k4, tmp, K1, K2, K3, K4, St):
    """One RK4 step of the state y (9,) and of its sensitivities S (9, ns) (the augmented system);
    k1..k4, tmp (9,) and K1..K4, St (9, ns) are work space."""
    _deriv(y, prm, spin, k1)
    _jac_mul(y, prm, spin, S, K1, ns)
    for i in range(9):
        tmp[i] = y[i] + 0.5 * h * k1[i]
        for j in range(ns):
            St[i, j] = S[i, j] + 0.5 * h * K1[i, j]
    _deriv(tmp, prm, spin, k2)
    _jac_mul(tmp, prm, spin, St, K2, ns)
    for i in range(9):
        tmp[i] = y[i] + 0.5 * h * k2[i]
        for j in range(ns):
            St[i, j] = S[i, j] + 0.5 * h * K2[i, j]
    _deriv(tmp, prm, spin, k3)
    _jac_mul(tmp, prm, spin, St, K3, ns)
    for i in range(9):
        tmp[i] = y[i] + h * k3[i]
        for j in range(ns):
            St[i, j] = S[i, j] + h * K3[i, j]
    _deriv(tmp, prm, spin, k4)
    _jac_mul(tmp, prm, spin, St, K4, ns)
    for i in range(9):
        yout[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for j in range(ns):
            Sout[i, j] = S[i, j] + h / 6.0 * (K1[i, j] + 2.0 * K2[i, j] + 2.0 * K3[i, j] + K4[i, j])


@njit(cache=True, fastmath=False)
def _bracket(y0, prm, spin, h, tmax, ystart):
    """Integrate from y0 to the start of the step in which z crosses 0 going down.

    Returns (status, t_start, s_guess): status 1 = crossing in the step from ystart (written) of
    length <= h with first guess s_guess for its length; 0 = lands at t = 0; -1 = never lands.
    """
    k1 = np.empty(9)
    k2 = np.empty(9)
    k3 = np.empty(9)
    k4 = np.empty(9)
    tmp = np.empty(9)
    y = y0.copy()
    ynext = np.empty(9)
    if y[2] == 0.0 and y[5] <= 0.0:
        ystart[:] = y
        return 0, 0.0, 0.0
    above = y[2] > 0.0 or (y[2] == 0.0 and y[5] > 0.0)
    t = 0.0
    while t < tmax:
        _rk4(y, prm, spin, h, ynext, k1, k2, k3, k4, tmp)
        if above:
            if ynext[2] <= 0.0:
                ystart[:] = y
                z0, z1 = y[2], ynext[2]
                s = h * z0 / (z0 - z1) if z0 - z1 > 0.0 else h
                return 1, t, s
        else:
            if ynext[2] > 0.0:
                above = True
            elif ynext[5] <= 0.0:
                return -1, t, 0.0
        y[:] = ynext
        t += h
    return -1, t, 0.0


@njit(cache=True, fastmath=False)
def _crossing(ystart, prm, spin, h, s, yend):
    """Newton on the length s of the last RK4 step so that z(s) = 0; writes the end state."""
    k1 = np.empty(9)
    k2 = np.empty(9)
    k3 = np.empty(9)
    k4 = np.empty(9)
    tmp = np.empty(9)
    for _ in range(30):
        _rk4(ystart, prm, spin, s, yend, k1, k2, k3, k4, tmp)
        vz = yend[5]
        if vz >= 0.0:
            break
        ds = yend[2] / vz
        s -= ds
        if abs(ds) < 1e-15 + 1e-13 * abs(s):
            break
    if s < 0.0:
        s = 0.0
    if s > 1.5 * h:
        s = 1.5 * h
    _rk4(ystart, prm, spin, s, yend, k1, k2, k3, k4, tmp)
    return s


@njit(cache=True, fastmath=False)
def landing_one(y0, prm, spin, h, tmax):
    """(x, y, t, valid) of one state y0 (9,)."""
    ystart = np.empty(9)
    yend = np.empty(9)
    status, t, s = _bracket(y0, prm, spin, h, tmax, ystart)
    if status < 0:
        return math.nan, math.nan, math.nan, False
    if status == 0:
        return y0[0], y0[1], 0.0, True
    s = _crossing(ystart, prm, spin, h, s, yend)
    return yend[0], yend[1], t + s, True


@njit(cache=True, fastmath=False)
def landing_batch(Y, prm, spin, h, tmax, out_xy, out_t, out_valid):
    """landing_one over the rows of Y (N, 9)."""
    for i in range(Y.shape[0]):
        x, y, t, ok = landing_one(Y[i], prm, spin, h, tmax)
        out_xy[i, 0] = x
        out_xy[i, 1] = y
        out_t[i] = t
        out_valid[i] = ok


@njit(cache=True, fastmath=False)
def landing_and_gradient(y0, prm, spin, h, tmax, grad):
    """Landing (x, y, t, valid) of y0 (9,) and grad (2, 9) = d (x, y) / d (p0, v0, w0): the same
    steps as :func:`landing_one`, with the sensitivities carried along."""
    ns = 6 if spin else 3
    for i in range(2):
        for j in range(9):
            grad[i, j] = math.nan
    k1 = np.empty(9)
    k2 = np.empty(9)
    k3 = np.empty(9)
    k4 = np.empty(9)
    tmp = np.empty(9)
    K1 = np.empty((9, ns))
    K2 = np.empty((9, ns))
    K3 = np.empty((9, ns))
    K4 = np.empty((9, ns))
    St = np.empty((9, ns))
    y = y0.copy()
    ynew = np.empty(9)
    S = np.zeros((9, ns))
    Snew = np.empty((9, ns))
    for j in range(ns):
        S[3 + j, j] = 1.0
    t = 0.0
    if y[2] == 0.0 and y[5] <= 0.0:
        crossed = True
    else:
        crossed = False
        above = y[2] > 0.0 or (y[2] == 0.0 and y[5] > 0.0)
        while t < tmax:
            _rk4_sens(y, S, prm, spin, h, ynew, Snew, ns, k1, k2, k3, k4, tmp, K1, K2, K3, K4, St)
            if above and ynew[2] <= 0.0:
                z0, z1 = y[2], ynew[2]
                s = h * z0 / (z0 - z1) if z0 - z1 > 0.0 else h
                s = _crossing(y, prm, spin, h, s, ynew)
                _rk4_sens(y, S, prm, spin, s, ynew, Snew, ns, k1, k2, k3, k4, tmp, K1, K2, K3, K4, St)
                y[:] = ynew
                S[:, :] = Snew
                t += s
                crossed = True
                break
            if not above:
                if ynew[2] > 0.0:
                    above = True
                elif ynew[5] <= 0.0:
                    break
            y[:] = ynew
            S[:, :] = Snew
            t += h
    if not crossed:
        return math.nan, math.nan, math.nan, False
    vx, vy, vz = y[3], y[4], y[5]
    if vz < 0.0:
        rx, ry = vx / vz, vy / vz
    else:
        rx, ry = math.inf, math.inf
    # position columns: d p(t) / d p0 = I
    grad[0, 0], grad[0, 1], grad[0, 2] = 1.0, 0.0, -rx
    grad[1, 0], grad[1, 1], grad[1, 2] = 0.0, 1.0, -ry
    for j in range(ns):
        grad[0, 3 + j] = S[0, j] - rx * S[2, j]
        grad[1, 3 + j] = S[1, j] - ry * S[2, j]
    for j in range(ns, 6):
        grad[0, 3 + j] = 0.0
        grad[1, 3 + j] = 0.0
    return y[0], y[1], t, True


@njit(cache=True, fastmath=False)
def states_at(y0, prm, spin, h, times, out):
    """States (len(times), 9) at the sorted non-negative ``times`` [s] (RK4 with step h, and one
    partial step from the last grid point to each time)."""
    k1 = np.empty(9)
    k2 = np.empty(9)
    k3 = np.empty(9)
    k4 = np.empty(9)
    tmp = np.empty(9)
    y = y0.copy()
    ynext = np.empty(9)
    t = 0.0
    for i in range(times.shape[0]):
        while t + h <= times[i]:
            _rk4(y, prm, spin, h, ynext, k1, k2, k3, k4, tmp)
            y[:] = ynext
            t += h
        _rk4(y, prm, spin, times[i] - t, ynext, k1, k2, k3, k4, tmp)
        out[i, :] = ynext


# --- the flight model ------------------------------------------------------------------------------

class DragFlight:
    """A ball in still air (module docstring): a :class:`simthrow.flight.base.FlightModel`.

    ball: a :class:`Ball`; air: an :class:`Air` (20 C sea level by default); magnus: add the Magnus
    lift of the ball's spin (and the spin's decay); g [m/s^2]; step: RK4 step [s] (None: the default
    of the module docstring, 50 ms for most balls).
    """

    def __init__(self, ball: Ball, air: Air = SEA_LEVEL, magnus: bool = False, g: float = G,
                 step: float | None = None):
        if not isinstance(ball, Ball):
            raise InputError(f"ball must be a Ball, got {type(ball).__name__}")
        if not isinstance(air, Air):
            raise InputError(f"air must be an Air, got {type(air).__name__}")
        self.ball = ball
        self.air = air
        self.magnus = bool(magnus)
        self._g = float(g)
        m, r = ball.mass, ball.radius
        aq = 0.5 * ball.drag_coefficient * air.density * math.pi * r * r / m
        as_ = 6.0 * math.pi * air.viscosity * r / m
        am = ball.magnus_coefficient * air.density * ball.volume / m if self.magnus else 0.0
        inertia = ball.inertia
        bs = 8.0 * math.pi * air.viscosity * r ** 3 / inertia if self.magnus else 0.0
        bq = ball.angular_drag * air.density * 8.0 / 15.0 * math.pi * r ** 5 / inertia if self.magnus else 0.0
        self._prm = np.array([self._g, aq, as_, am, bs, bq])
        if step is None:
            rate = aq * 30.0 + as_
            step = min(MAX_STEP, RATE_STEP / rate) if rate > 0 else MAX_STEP
        if not (math.isfinite(step) and step > 0):
            raise InputError(f"integration step must be positive, got {step}")
        self.step = float(step)

    @property
    def name(self) -> str:
        return "drag+magnus" if self.magnus else "drag"

    @property
    def gravity(self) -> float:
        return self._g

    @property
    def kernel_parameters(self) -> tuple:
        """(prm, magnus, step, max_time): the arguments the compiled landing kernels take after the state."""
        return self._prm, self.magnus, self.step, MAX_TIME

    @property
    def coefficients(self) -> dict:
        """The ODE's coefficients (module docstring): a_q [1/m], a_s [1/s], a_m [-], b_s [1/s], b_q [-]."""
        return dict(zip(("a_q", "a_s", "a_m", "b_s", "b_q"), map(float, self._prm[1:])))

    def _states(self, p, v, w):
        p = np.asarray(p, dtype=float)
        v = np.asarray(v, dtype=float)
        shape = np.broadcast_shapes(p.shape, v.shape)
        if shape[-1:] != (3,):
            raise InputError(f"positions and velocities must have a last axis of 3, got {shape}")
        y = np.zeros(shape[:-1] + (9,))
        y[..., 0:3] = p
        y[..., 3:6] = v
        if w is not None and self.magnus:
            y[..., 6:9] = np.asarray(w, dtype=float)
        return y

    def landing(self, p, v, w=None) -> Landing:
        y = self._states(p, v, w)
        flat = np.ascontiguousarray(y.reshape(-1, 9))
        xy = np.empty((flat.shape[0], 2))
        t = np.empty(flat.shape[0])
        ok = np.empty(flat.shape[0], dtype=np.bool_)
        landing_batch(flat, self._prm, self.magnus, self.step, MAX_TIME, xy, t, ok)
        lead = y.shape[:-1]
        return Landing(point=xy.reshape(lead + (2,)), time=t.reshape(lead), valid=ok.reshape(lead))

    def landing_gradient(self, p, v, w=None) -> LandingGradient:
        y = self._states(np.asarray(p, dtype=float).reshape(3), np.asarray(v, dtype=float).reshape(3),
                         None if w is None else np.asarray(w, dtype=float).reshape(3))
        grad = np.empty((2, 9))
        x, yy, t, ok = landing_and_gradient(y, self._prm, self.magnus, self.step, MAX_TIME, grad)
        if not ok:
            nan = np.full((2, 3), np.nan)
            return LandingGradient(np.full(2, np.nan), float("nan"), nan, nan.copy(), np.zeros((2, 3)))
        return LandingGradient(np.array([x, yy]), float(t), grad[:, 0:3].copy(), grad[:, 3:6].copy(),
                               grad[:, 6:9].copy())

    def path(self, p, v, w, times) -> np.ndarray:
        times = np.asarray(times, dtype=float)
        if times.ndim != 1 or np.any(times < 0) or np.any(np.diff(times) < 0):
            raise InputError("path times must be a sorted 1-D array of non-negative times [s]")
        y = self._states(np.asarray(p, dtype=float).reshape(3), np.asarray(v, dtype=float).reshape(3),
                         None if w is None else np.asarray(w, dtype=float).reshape(3))
        out = np.empty((times.shape[0], 9))
        states_at(y, self._prm, self.magnus, self.step, np.ascontiguousarray(times), out)
        return out[:, 0:3].copy()

    def spin_path(self, w, times) -> np.ndarray:
        """Angular velocity (len(times), 3) [rad/s] of a ball released spinning at w (decay only)."""
        return self._states_w(w, times)

    def _states_w(self, w, times):
        y = np.zeros(9)
        y[6:9] = np.asarray(w, dtype=float).reshape(3)
        times = np.asarray(times, dtype=float)
        out = np.empty((times.shape[0], 9))
        states_at(y, self._prm, self.magnus, self.step, np.ascontiguousarray(times), out)
        return out[:, 6:9].copy()

    def to_dict(self) -> dict:
        return {"model": self.name, "gravity": self._g, "ball": self.ball.to_dict(), "air": self.air.to_dict(),
                "magnus_coefficient": self.ball.magnus_coefficient if self.magnus else 0.0,
                "step": self.step}


def mujoco_fluid(ball: Ball, air: Air = SEA_LEVEL, magnus: bool = False) -> dict:
    """The MuJoCo settings under which a free sphere flies as :class:`DragFlight` predicts.

    Returns {"density": rho [kg/m^3], "viscosity": mu [Pa s] (for ``<option>``), "fluidshape":
    "ellipsoid", "fluidcoef": (blunt, slender, angular, kutta, magnus)} for the ball geom: blunt =
    C_d / 2 (MuJoCo's force on a sphere is ``-(blunt rho pi r^2 |v| + 6 pi mu r) v``), slender = 0
    and kutta = 0 (they vanish for a sphere anyway), angular = the ball's angular-drag coefficient,
    magnus = C_M (0 without spin lift) + 1/2: the 1/2 cancels MuJoCo's added-mass lift
    ``-1/2 rho V (w x v)`` on a spinning sphere (module docstring). Only the ball gets these; the
    scene keeps the arm's links out of the air (:class:`simthrow.model.scene.Fluid` with arm False,
    see docs/air.md).
    """
    cm = ball.magnus_coefficient if magnus else 0.0
    return {"density": air.density, "viscosity": air.viscosity, "fluidshape": "ellipsoid",
            "fluidcoef": (0.5 * ball.drag_coefficient, 0.0, ball.angular_drag, 0.0, cm + VIRTUAL_MASS_SPHERE)}
