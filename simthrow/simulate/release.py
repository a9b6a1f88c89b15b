"""When the ball really leaves the hand: gripper latency and jitter (spec section 8), the linear
prediction of what a release-time error does to the landing, and the ball's state along a rollout
at any instant.

Release model
-------------
A real gripper opens some latency L [s] after its open command, plus a random jitter. With the
throw's planned release at t_R the command goes out at

    t_cmd = t_R - L   (``compensate``: the known latency is sent early)   or   t_cmd = t_R  (not)

and the weld lets go at ``t_act = t_cmd + L + e``, with ``e ~ N(0, jitter^2)``. Without
compensation the release is L late on average; with it, only the jitter remains. simthrow's
rollout (:func:`simthrow.simulate.rollout.simulate`, ``release_time=t_act``) switches the weld off
at exactly ``t_act``: the step that contains it is split in two (see there), so no quantisation to
the timestep is added.

Linear prediction (spec section 8)
----------------------------------
A release at t_R + dt takes the ball's state at that instant: to first order ``dp = v dt`` and
``dv = a dt``, where ``a = J qdd + Jdot qdot`` is the hand's acceleration (``Jdot qdot`` is
``dvel_dq @ qdot`` of :meth:`simthrow.model.kinematics.SerialChain.state`). The landing point d
(:meth:`simthrow.flight.base.FlightModel.landing_gradient`) moves by

    dd/dt = (dd/dp) v + (dd/dv) a          [m/s]

With a jerk limit the joint acceleration is zero at t_R and a is the centripetal ``Jdot qdot`` on
both sides. With acceleration limits only (the UR5e's) the joint acceleration jumps from +a to -a
at t_R, so the slope is k1 before and k2 after the planned release; the along-throw shift of a
normal error of standard deviation s is then ``k1 dt`` for dt < 0 and ``k2 dt`` for dt > 0, whose
standard deviation is exactly ``s sqrt((k1^2 + k2^2) / 2 - (k2 - k1)^2 / (2 pi))`` (equal to
``|k| s`` when k1 = k2). A joint-speed scale error s (qdot -> (1 + s) qdot, the same positions) moves
the release velocity by ``s v`` and the landing by ``(dd/dv) v`` per unit s; independent errors
add in quadrature.

The throw direction ("along") is the horizontal direction of the planned release velocity: the
ball's ground track is the straight line from the release point along it, ending at the landing.

The ball between recorded states
--------------------------------
:func:`held_ball_state` gives the held ball's centre at any instant of a rollout by cubic Hermite
interpolation of the recorded positions and velocities at the step boundaries. The simulated motion
is smooth inside a step (the torque is held constant over it), so this reproduces what a rollout
that releases at that instant (a split step) gives, to 2e-5 m/s (tests: the 6R and the Panda).

That is the motion of an arm whose torque is updated once per step. Within a step it does not
follow the plan exactly where the plan's acceleration changes fast: the Panda's jerk limits
(3750-10000 rad/s^3) change the joint acceleration by up to 10 rad/s^2 within a millisecond of the
release, and a torque held for 1 ms then leaves the hand up to 1.3 mm/s off the planned velocity
between the steps (a rollout at 0.1 ms agrees with the plan to 0.01 mm/s). Given the chain and the
planned trajectory, :func:`held_ball_state` instead returns the planned site state at that instant
plus the simulated offset from it interpolated between the steps: the motion under a controller
much faster than the timestep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.errors import InputError
from simthrow.flight.base import FlightModel
from simthrow.flight.vacuum import VACUUM


def _check_time(name: str, value, *, positive_or_zero: bool = True) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number [s], got {value!r}") from None
    if not math.isfinite(x) or (positive_or_zero and x < 0):
        raise InputError(f"{name} must be finite and >= 0 [s], got {value}")
    return x


@dataclass(frozen=True)
class ReleaseEvent:
    """One release: ``latency`` [s] and ``jitter`` [s] (standard deviation) of the gripper,
    ``compensated`` (the command went out early by the latency), ``command_time`` [s] (trajectory
    time of the open command), ``actual_release_time`` [s] (when the weld let go); and, not in the
    JSON record, ``planned_release_time`` [s] and the drawn jitter ``error`` [s]."""

    latency: float
    jitter: float
    compensated: bool
    command_time: float
    actual_release_time: float
    planned_release_time: float
    error: float

    @property
    def delay(self) -> float:
        """Actual minus planned release time [s]."""
        return self.actual_release_time - self.planned_release_time

    def to_dict(self) -> dict:
        return {"latency": self.latency, "jitter": self.jitter, "compensated": bool(self.compensated),
                "command_time": self.command_time, "actual_release_time": self.actual_release_time}


@dataclass(frozen=True)
class ReleaseTiming:
    """The gripper's timing: it opens ``latency`` [s] after the command, plus a normal jitter of
    standard deviation ``jitter`` [s]; ``compensate`` sends the command ``latency`` early."""

    latency: float = 0.0
    jitter: float = 0.0
    compensate: bool = False

    def __post_init__(self):
        object.__setattr__(self, "latency", _check_time("release latency", self.latency))
        object.__setattr__(self, "jitter", _check_time("release jitter", self.jitter))
        if not isinstance(self.compensate, (bool, np.bool_)):
            raise InputError(f"compensate must be True or False, got {self.compensate!r}")
        object.__setattr__(self, "compensate", bool(self.compensate))

    @property
    def ideal(self) -> bool:
        """True when the weld lets go exactly at the command (no latency, no jitter)."""
        return self.latency == 0.0 and self.jitter == 0.0

    def command_time(self, planned_release_time: float) -> float:
        """Trajectory time [s] at which the open command goes out."""
        t_r = float(planned_release_time)
        return t_r - self.latency if self.compensate else t_r

    def event(self, planned_release_time: float, error: float = 0.0) -> ReleaseEvent:
        """The release with a given jitter draw ``error`` [s]."""
        t_cmd = self.command_time(planned_release_time)
        return ReleaseEvent(latency=self.latency, jitter=self.jitter, compensated=self.compensate,
                            command_time=t_cmd, actual_release_time=t_cmd + self.latency + float(error),
                            planned_release_time=float(planned_release_time), error=float(error))

    def draw(self, planned_release_time: float, rng: np.random.Generator | int | None = 0) -> ReleaseEvent:
        """One release with its jitter drawn from ``rng`` (a Generator or a seed)."""
        if not isinstance(rng, np.random.Generator):
            rng = np.random.default_rng(rng)
        error = self.jitter * float(rng.standard_normal()) if self.jitter > 0 else 0.0
        return self.event(planned_release_time, error)

    def to_dict(self) -> dict:
        return {"latency": self.latency, "jitter": self.jitter, "compensate": self.compensate}


# --- linear prediction -----------------------------------------------------------------------------

@dataclass(frozen=True)
class ReleaseSensitivity:
    """First-order landing shifts of one planned release (spec section 8).

    landing (2,) [m]: planned landing point; along (2,), across (2,): unit vectors along and across
    the throw (horizontal release velocity, and it turned +90 deg); dd_dt_before, dd_dt_after (2,)
    [m/s]: landing shift per second of release-time error for an early (dt < 0) and a late (dt > 0)
    release (equal with a jerk limit); dd_ds (2,) [m]: landing shift per unit joint-speed scale
    error; hand_acceleration_before/after (3,) [m/s^2].
    """

    landing: np.ndarray
    along: np.ndarray
    across: np.ndarray
    dd_dt_before: np.ndarray
    dd_dt_after: np.ndarray
    dd_ds: np.ndarray
    hand_acceleration_before: np.ndarray
    hand_acceleration_after: np.ndarray

    @property
    def dd_dt(self) -> np.ndarray:
        """Mean of the two one-sided slopes (2,) [m/s] (the slope itself with a jerk limit)."""
        return 0.5 * (self.dd_dt_before + self.dd_dt_after)

    def shift(self, dt: float, s: float = 0.0) -> np.ndarray:
        """Predicted landing shift (2,) [m] for a release-time error dt [s] and speed error s."""
        slope = self.dd_dt_before if dt < 0 else self.dd_dt_after
        return slope * float(dt) + self.dd_ds * float(s)

    def std_along(self, jitter: float, speed_error: float = 0.0) -> float:
        """Predicted standard deviation [m] along the throw of the landings for normal release-time
        errors (std ``jitter`` [s]) and independent joint-speed scale errors (std ``speed_error``)."""
        k1, k2 = float(self.dd_dt_before @ self.along), float(self.dd_dt_after @ self.along)
        var_t = ((k1 * k1 + k2 * k2) / 2.0 - (k2 - k1) ** 2 / (2.0 * math.pi)) * jitter ** 2
        var_s = (float(self.dd_ds @ self.along) * speed_error) ** 2
        return math.sqrt(max(var_t, 0.0) + var_s)

    def to_dict(self) -> dict:
        return {"landing": self.landing.tolist(), "along": self.along.tolist(),
                "dd_dt_before": self.dd_dt_before.tolist(), "dd_dt_after": self.dd_dt_after.tolist(),
                "dd_ds": self.dd_ds.tolist()}


def release_sensitivity(chain, q, qdot, qdd_before=None, qdd_after=None,
                        flight: FlightModel = VACUUM) -> ReleaseSensitivity:
    """Linear landing sensitivity of the release state (q, qdot) of ``chain``
    (:class:`simthrow.model.kinematics.SerialChain`), with joint accelerations [rad/s^2] just before
    and after the release (zero, the jerk-limited case, when None), under ``flight``."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    st = chain.state(q, qdot)
    p, v, jac, dvdq = st.position[0], st.velocity[0], st.jacobian[0], st.dvel_dq[0]
    grad = flight.landing_gradient(p, v)
    if not np.all(np.isfinite(grad.point)):
        raise InputError("the release state does not reach the landing plane")
    centripetal = dvdq @ qdot

    def accel(qdd):
        return centripetal if qdd is None else centripetal + jac @ np.asarray(qdd, dtype=float)

    a1, a2 = accel(qdd_before), accel(qdd_after)
    vxy = v[:2]
    norm = float(np.linalg.norm(vxy))
    along = vxy / norm if norm > 0 else np.array([1.0, 0.0])
    across = np.array([-along[1], along[0]])
    return ReleaseSensitivity(
        landing=np.asarray(grad.point, dtype=float), along=along, across=across,
        dd_dt_before=grad.d_dp @ v + grad.d_dv @ a1, dd_dt_after=grad.d_dp @ v + grad.d_dv @ a2,
        dd_ds=grad.d_dv @ v, hand_acceleration_before=a1, hand_acceleration_after=a2)


def trajectory_sensitivity(chain, trajectory, flight: FlightModel = VACUUM, eps: float = 1e-9) -> ReleaseSensitivity:
    """:func:`release_sensitivity` of a planned throw trajectory's release, with its joint
    accelerations just before (``t_R - eps``) and at (right-continuous) the release."""
    t_r = float(trajectory.release_time)
    _, _, qdd_before = trajectory.sample(t_r - eps)
    _, _, qdd_after = trajectory.sample(t_r)
    return release_sensitivity(chain, trajectory.q_release, trajectory.qdot_release, qdd_before, qdd_after, flight)


# --- the held ball at any instant ------------------------------------------------------------------

def hermite(times: np.ndarray, pos: np.ndarray, vel: np.ndarray, t) -> tuple:
    """Cubic Hermite interpolation of positions (T, 3) and velocities (T, 3) recorded at increasing
    ``times`` (T,) [s], at instants t (m,): returns positions (m, 3) and velocities (m, 3) (the
    interpolant's derivative). Instants outside [times[0], times[-1]] raise InputError."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.size and (t.min() < times[0] - 1e-12 or t.max() > times[-1] + 1e-12):
        raise InputError(f"release times {t.min():.4f}..{t.max():.4f} s are outside the recorded "
                         f"{times[0]:.4f}..{times[-1]:.4f} s")
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    h = (times[i + 1] - times[i])[:, None]
    s = ((t - times[i]) / (times[i + 1] - times[i]))[:, None]
    p0, p1, v0, v1 = pos[i], pos[i + 1], vel[i] * h, vel[i + 1] * h
    s2, s3 = s * s, s * s * s
    p = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * v0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * v1
    dp = (6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * v0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * v1
    return p, dp / h


def held_ball_state(rollout, t, chain=None, trajectory=None) -> tuple:
    """Ball centre position (m, 3) [m] and velocity (m, 3) [m/s] at trajectory times t (m,) [s] of a
    rollout in which the ball is still held then (rows before ``rollout.release_index``); with the
    ``chain`` and planned ``trajectory``, the planned site state plus the interpolated simulated
    offset (continuous-time control), else the Hermite of the recorded states (what a rollout
    released at that instant gives; module docstring)."""
    k = rollout.release_index
    times = rollout.times[:k + 1]
    bq, bv = rollout.ball_qpos_adr, rollout.ball_dof_adr
    pos = rollout.qpos[:k + 1, bq:bq + 3]
    vel = rollout.qvel[:k + 1, bv:bv + 3]
    if np.any(rollout.model.body_ipos[_ball_body(rollout)] != 0):
        raise InputError("held_ball_state needs a ball whose centre of mass is its body origin")
    if chain is None or trajectory is None:
        return hermite(times, pos, vel, t)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.size and (t.min() < times[0] - 1e-12 or t.max() > times[-1] + 1e-12):
        raise InputError(f"release times {t.min():.4f}..{t.max():.4f} s are outside the recorded "
                         f"{times[0]:.4f}..{times[-1]:.4f} s")
    q_rows, qd_rows, _ = trajectory.sample(times)
    p_rows, v_rows = chain.release(q_rows, qd_rows)
    q_t, qd_t, _ = trajectory.sample(t)
    p_t, v_t = chain.release(q_t, qd_t)
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    f = ((t - times[i]) / (times[i + 1] - times[i]))[:, None]
    dp, dv = pos - p_rows, vel - v_rows
    return (p_t + (1 - f) * dp[i] + f * dp[i + 1], v_t + (1 - f) * dv[i] + f * dv[i + 1])


def _ball_body(rollout) -> int:
    jid = [j for j in range(rollout.model.njnt) if rollout.model.jnt_qposadr[j] == rollout.ball_qpos_adr]
    return int(rollout.model.jnt_bodyid[jid[0]])


EXACT_FLIGHT_STEPS = 10
"""Timestep multiple of a ball-only model when its flight is integrated exactly at any step."""


def ball_flight_model(model: mujoco.MjModel, ball_body: int) -> mujoco.MjModel:
    """A model with only the ball: its body (mass, inertia, geoms with their fluid parameters) on a
    free joint, and the source model's options (timestep, integrator, gravity, air density,
    viscosity, wind). Once released, the ball of a throwing scene touches nothing, so it flies in
    this model exactly as in the whole scene, at a fraction of the cost of stepping the arm too.

    Without air (density and viscosity 0) under RK4 the only force is gravity, a constant
    acceleration that RK4 integrates exactly at any step: the ball-only model then steps
    ``EXACT_FLIGHT_STEPS`` times the scene's timestep, for the same flight to rounding."""
    spec = mujoco.MjSpec()
    exact = (model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and model.opt.density == 0.0
             and model.opt.viscosity == 0.0)
    spec.option.timestep = model.opt.timestep * (EXACT_FLIGHT_STEPS if exact else 1)
    spec.option.integrator = model.opt.integrator
    spec.option.gravity = model.opt.gravity.copy()
    spec.option.density = model.opt.density
    spec.option.viscosity = model.opt.viscosity
    spec.option.wind = model.opt.wind.copy()
    body = spec.worldbody.add_body(name="ball")
    body.add_freejoint(name="ball_joint")
    body.explicitinertial = True
    body.mass = float(model.body_mass[ball_body])
    body.ipos = model.body_ipos[ball_body].copy()
    body.iquat = model.body_iquat[ball_body].copy()
    body.inertia = model.body_inertia[ball_body].copy()
    first_geom = int(model.body_geomadr[ball_body])
    for g in range(first_geom, first_geom + int(model.body_geomnum[ball_body])):
        geom = body.add_geom(type=mujoco.mjtGeom(model.geom_type[g]), size=model.geom_size[g].copy(),
                             pos=model.geom_pos[g].copy(), quat=model.geom_quat[g].copy(),
                             contype=0, conaffinity=0, mass=0.0)
        geom.fluid_ellipsoid = float(model.geom_fluid[g, 0])
        geom.fluid_coefs = model.geom_fluid[g, 1:6].copy()
    out = spec.compile()
    out.body_mass[1] = model.body_mass[ball_body]  # geoms of zero mass: the inertial is the ball's own
    out.body_inertia[1] = model.body_inertia[ball_body]
    return out
