"""Full throw trajectory from a release state (spec section 5).

Segment 1 takes the arm from rest at the start pose to the release state (q_R, qdot_R, zero
acceleration) at the release time t_R, every joint arriving together; segment 2 brings it from the
release state back to rest as fast as possible. Both segments are time-optimal and jerk-limited
(or acceleration-limited when the limits have no jerk bound) and are computed with Ruckig.

Construction
------------
The start pose is the least-displacement one of spec section 4:
``q_start = q_R - sign(qdot_R) * displacement(|qdot_R|, a, j)``, and the end pose its mirror
``q_end = q_R + sign(qdot_R) * displacement(...)`` (stopping from qdot_R with zero acceleration is
the time reverse of starting). With exactly the least displacement, the only profile that reaches
qdot_R is the time-optimal one: a joint that has more time than its own minimum T_i cannot use a
slower profile (any slower way of reaching the same speed covers more distance), it can only wait at
rest first. So each joint gets its own time-optimal profile, computed by a one-joint Ruckig instance
with the *velocity* control interface (rest -> (qdot_R, 0), position free; and (qdot_R, 0) -> rest),
and is shifted in time: joint i rests at q_start_i until t_R - T_i with t_R = max_i T_i, and after
the release it stops on its own and then rests at q_end_i. The total duration, t_R + max_i of the
stopping times, is the least possible.

Why not one multi-joint Ruckig call with the position interface and time synchronisation?
Ruckig 0.19 does find the wait-then-go profiles in that case, but the position interface at exactly
the least displacement is a degenerate boundary problem: for acceleration-only limits (infinite
jerk) it raises for about one input in a hundred, and for tiny speeds its final position is only
accurate in absolute, not relative, terms. The velocity interface has neither problem: its
displacement equals :func:`simthrow.model.limits.displacement` to about 1e-15 relative.

Details
-------
- Acceleration-only limits (``limits.jerk is None``) use Ruckig's second-order profiles
  (``max_jerk = inf``): bang-bang acceleration, jumping at the switching times. At the release the
  acceleration then jumps from +a to -a; :meth:`ThrowTrajectory.sample` is right-continuous, so it
  returns the braking value at t_R. With a jerk limit everything but the jerk is continuous and
  the acceleration at t_R is zero.
- Ruckig gets ``max_velocity = max(qdot_max, |qdot_R|) * (1 + 1e-9)`` so that a release at exactly
  the speed limit is accepted; the velocity interface never exceeds its target speed anyway. A
  release above the speed limit is planned all the same and shows as a negative velocity margin.
- Position bounds are not given to Ruckig (it does not enforce them along a trajectory); they are
  checked by :meth:`ThrowTrajectory.check`. A start or end pose outside the bounds by less than
  1e-9 rad (rounding when the release sits exactly on the KTOP bound q_R - dq = q_min) is clipped
  onto the bound; the motion segment is then computed from the clipped pose, so its arrival at q_R
  is off by that same amount at most.
- Sampling evaluates the piecewise-cubic profiles (Ruckig's phases: durations ``t``, jerks ``j``
  and phase-start states ``p, v, a``) with numpy, vectorised over sample times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from simthrow.errors import LimitError, SimthrowError
from simthrow.model.limits import Limits, displacement
from simthrow.trajectory._ruckig import VMAX_SLACK as _VMAX_SLACK
from simthrow.trajectory._ruckig import velocity_profile

_CLIP_TOL = 1e-9  # [rad] start/end pose excursions beyond a position bound that count as rounding


@dataclass(frozen=True)
class LimitMargins:
    """Worst (smallest) margin of each limit over all samples and joints, in the limit's unit.

    Negative means violated. position [rad]: min of (q - q_min, q_max - q); velocity [rad/s]:
    min of qdot_max - |qdot|; acceleration [rad/s^2]; jerk [rad/s^3], None without a jerk limit.
    """

    position: float
    velocity: float
    acceleration: float
    jerk: float | None

    def ok(self, tol: float = 1e-9) -> bool:
        """True when no margin is below -tol."""
        vals = [self.position, self.velocity, self.acceleration]
        if self.jerk is not None:
            vals.append(self.jerk)
        return min(vals) >= -tol

    def to_dict(self) -> dict:
        return {"position": self.position, "velocity": self.velocity,
                "acceleration": self.acceleration, "jerk": self.jerk}


def _as_state(name: str, value, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise SimthrowError(f"{name} needs {n} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise SimthrowError(f"{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class ThrowTrajectory:
    """Rest at q_start -> release (q_release, qdot_release, zero acceleration) at release_time ->
    rest at q_end at duration. Arrays of shape (n,), SI units, radians.

    Evaluated as one piecewise cubic per joint: piece k starts at ``_t0[i, k]`` with state
    ``_p, _v, _a`` and constant jerk ``_j`` (shape (n, K), padded with pieces starting at +inf).
    """

    q_start: np.ndarray
    q_end: np.ndarray
    release_time: float
    duration: float
    q_release: np.ndarray
    qdot_release: np.ndarray
    limits: Limits = field(repr=False)
    _t0: np.ndarray = field(repr=False)
    _p: np.ndarray = field(repr=False)
    _v: np.ndarray = field(repr=False)
    _a: np.ndarray = field(repr=False)
    _j: np.ndarray = field(repr=False)

    @property
    def n(self) -> int:
        return len(self.q_release)

    def _eval(self, t):
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        ts = t_arr.reshape(-1)
        m, n = ts.size, self.n
        q = np.empty((m, n))
        qd = np.empty((m, n))
        qdd = np.empty((m, n))
        jk = np.empty((m, n))
        for i in range(n):
            idx = np.searchsorted(self._t0[i], ts, side="right") - 1
            np.clip(idx, 0, None, out=idx)
            tau = np.maximum(ts - self._t0[i, idx], 0.0)  # before t=0: the first (rest) piece
            p0, v0, a0, j0 = self._p[i, idx], self._v[i, idx], self._a[i, idx], self._j[i, idx]
            q[:, i] = p0 + tau * (v0 + tau * (a0 / 2.0 + tau * j0 / 6.0))
            qd[:, i] = v0 + tau * (a0 + tau * j0 / 2.0)
            qdd[:, i] = a0 + tau * j0
            jk[:, i] = j0
        if scalar:
            return q[0], qd[0], qdd[0], jk[0]
        return q, qd, qdd, jk

    def sample(self, t):
        """(q, qd, qdd) at time(s) t [s]: each (m, n) for t of shape (m,), (n,) for scalar t.

        Right-continuous at switching times; constant (rest) before 0 and after ``duration``.
        """
        return self._eval(t)[:3]

    def jerk_at(self, t):
        """Jerk [rad/s^3] at time(s) t, shaped like :meth:`sample`'s outputs (right-continuous)."""
        return self._eval(t)[3]

    def switch_times(self) -> np.ndarray:
        """Sorted times [s] at which some joint changes profile phase (0 and duration included)."""
        t0 = self._t0[np.isfinite(self._t0)]
        return np.unique(np.concatenate([t0, [0.0, self.duration]]))

    def _critical_times(self) -> np.ndarray:
        """Times inside pieces where a joint's velocity (position extremum) or acceleration
        (velocity extremum) crosses zero: the only interior places a limit can be worst."""
        out = []
        t0, v, a, j = self._t0, self._v, self._a, self._j
        t1 = np.concatenate([t0[:, 1:], np.full((self.n, 1), np.inf)], axis=1)
        t1 = np.minimum(t1, self.duration)
        length = t1 - t0
        fin = np.isfinite(t0) & (length > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            # acceleration zero: a + j tau = 0
            tau = np.where(j != 0, -a / j, np.nan)
            out.append((t0 + tau)[fin & (tau > 0) & (tau < length)])
            # velocity zero: v + a tau + j tau^2 / 2 = 0
            disc = a * a - 2.0 * j * v
            sq = np.sqrt(np.maximum(disc, 0.0))
            for sgn in (1.0, -1.0):
                tau = np.where(j != 0, (-a + sgn * sq) / j, np.where(a != 0, -v / a, np.nan))
                good = fin & (disc >= 0) & (tau > 0) & (tau < length)
                out.append((t0 + tau)[good])
        return np.concatenate(out) if out else np.empty(0)

    def check(self, limits: Limits, dt: float = 1e-3) -> LimitMargins:
        """Worst margins of every limit, sampled every ``dt`` [s], at every switching time and at
        the interior zero crossings of velocity and acceleration (where position and velocity have
        their extrema), so that the result is exact up to rounding."""
        if not (dt > 0 and math.isfinite(dt)):
            raise SimthrowError(f"check step must be positive, got {dt}")
        if limits.n != self.n:
            raise LimitError(f"limits are for {limits.n} joints, the trajectory has {self.n}")
        grid = np.arange(0.0, self.duration + dt, dt)
        ts = np.concatenate([grid[grid <= self.duration], self.switch_times(), self._critical_times(),
                             [self.release_time]])
        q, qd, qdd, jk = self._eval(ts)
        pos = float(np.min(np.minimum(q - limits.q_min, limits.q_max - q)))
        vel = float(np.min(limits.velocity - np.abs(qd)))
        acc = float(np.min(limits.accel - np.abs(qdd))) if limits.accel is not None else math.inf
        jerk = float(np.min(limits.jerk - np.abs(jk))) if limits.jerk is not None else None
        return LimitMargins(position=pos, velocity=vel, acceleration=acc, jerk=jerk)

    def sample_ruckig(self, t):
        """Reference evaluation of (q, qd, qdd) with Ruckig's own ``at_time``, re-planning each
        joint's segments; one sample at a time and slow, for verification only. t of shape (m,)."""
        ts = np.asarray(t, dtype=float).reshape(-1)
        lim = self.limits
        vmax = np.maximum(lim.velocity, np.abs(self.qdot_release)) * (1.0 + _VMAX_SLACK)
        jmax = lim.jerk if lim.jerk is not None else np.full(self.n, math.inf)
        out = np.zeros((3, ts.size, self.n))
        for i in range(self.n):
            v = float(self.qdot_release[i])
            if v == 0.0:
                out[0, :, i] = self.q_release[i]
                continue
            tr1, _ = velocity_profile(0.0, v, vmax[i], lim.accel[i], jmax[i], float(self.q_start[i]))
            tr2, _ = velocity_profile(v, 0.0, vmax[i], lim.accel[i], jmax[i], float(self.q_release[i]))
            s1 = self.release_time - tr1.duration
            for k, tk in enumerate(ts):
                if tk < s1:  # resting before this joint's own start
                    state = ([self.q_start[i]], [0.0], [0.0])
                elif tk < self.release_time:
                    state = tr1.at_time(tk - s1)
                elif tk - self.release_time < tr2.duration:
                    state = tr2.at_time(tk - self.release_time)
                else:  # resting after this joint's own stop
                    state = ([self.q_end[i]], [0.0], [0.0])
                for c in range(3):
                    out[c, k, i] = state[c][0]
        return out[0], out[1], out[2]

    def to_dict(self) -> dict:
        return {"duration": float(self.duration), "release_time": float(self.release_time),
                "q_start": [float(x) for x in self.q_start], "q_end": [float(x) for x in self.q_end],
                "q_release": [float(x) for x in self.q_release],
                "qdot_release": [float(x) for x in self.qdot_release]}


def _clip_tiny(q: np.ndarray, lim: Limits) -> np.ndarray:
    low = (q < lim.q_min) & (q >= lim.q_min - _CLIP_TOL)
    high = (q > lim.q_max) & (q <= lim.q_max + _CLIP_TOL)
    return np.where(low, lim.q_min, np.where(high, lim.q_max, q))


def plan_throw(q_release, qdot_release, limits: Limits) -> ThrowTrajectory:
    """Time-optimal rest -> release -> rest trajectory through (q_release, qdot_release) with zero
    acceleration at the release, from the least-displacement start pose (see the module docstring).

    Needs ``limits.accel`` (LimitError otherwise); ``limits.jerk`` None means acceleration-limited.
    Limits are not checked here: call :meth:`ThrowTrajectory.check`.
    """
    if limits.accel is None:
        raise LimitError("a throw trajectory needs an acceleration limit")
    n = limits.n
    q_r = _as_state("release position", q_release, n)
    v_r = _as_state("release velocity", qdot_release, n)
    amax = limits.accel
    jerk = limits.jerk
    jmax = jerk if jerk is not None else np.full(n, math.inf)
    vmax = np.maximum(limits.velocity, np.abs(v_r)) * (1.0 + _VMAX_SLACK)

    dq = displacement(np.abs(v_r), amax, jerk)
    sign = np.sign(v_r)
    q_start = _clip_tiny(q_r - sign * dq, limits)
    q_end = _clip_tiny(q_r + sign * dq, limits)

    seg1, seg2 = [], []
    for i in range(n):
        if v_r[i] == 0.0:
            empty = tuple(np.empty(0) for _ in range(5))
            seg1.append(empty)
            seg2.append(empty)
            continue
        seg1.append(velocity_profile(0.0, v_r[i], vmax[i], amax[i], jmax[i], q_start[i])[1])
        seg2.append(velocity_profile(v_r[i], 0.0, vmax[i], amax[i], jmax[i], q_r[i])[1])
    t1 = np.array([s[0].sum() for s in seg1])
    t2 = np.array([s[0].sum() for s in seg2])
    t_r = float(t1.max()) if n else 0.0
    duration = t_r + (float(t2.max()) if n else 0.0)

    rows = []
    for i in range(n):
        d1, p1, v1, a1, j1 = seg1[i]
        d2, p2, v2, a2, j2 = seg2[i]
        s1 = t_r - t1[i]
        start1 = np.clip(s1 + np.concatenate([[0.0], np.cumsum(d1)[:-1]]), s1, t_r) if d1.size else np.empty(0)
        start2 = np.clip(t_r + np.concatenate([[0.0], np.cumsum(d2)[:-1]]), t_r, duration) if d2.size else np.empty(0)
        # the final rest piece starts where this joint's stop ends
        t_stop = min(t_r + t2[i], duration)
        t0 = np.concatenate([[0.0], start1, start2, [t_stop]])
        t0 = np.maximum.accumulate(t0)
        pp = np.concatenate([[q_start[i]], p1, p2, [q_end[i] if v_r[i] != 0.0 else q_r[i]]])
        if v_r[i] == 0.0:
            pp[0] = q_r[i]
        vv = np.concatenate([[0.0], v1, v2, [0.0]])
        aa = np.concatenate([[0.0], a1, a2, [0.0]])
        jj = np.concatenate([[0.0], j1, j2, [0.0]])
        rows.append((t0, pp, vv, aa, jj))
    width = max(len(r[0]) for r in rows) if rows else 1

    def pad(k, fill_last):
        out = np.empty((n, width))
        for i, r in enumerate(rows):
            x = r[k]
            out[i, : len(x)] = x
            out[i, len(x):] = np.inf if not fill_last else x[-1]
        return out

    q_start_out = np.where(v_r == 0.0, q_r, q_start)
    q_end_out = np.where(v_r == 0.0, q_r, q_end)
    return ThrowTrajectory(q_start=q_start_out, q_end=q_end_out, release_time=t_r, duration=duration,
                           q_release=q_r, qdot_release=v_r, limits=limits,
                           _t0=pad(0, False), _p=pad(1, True), _v=pad(2, True), _a=pad(3, True),
                           _j=pad(4, True))
