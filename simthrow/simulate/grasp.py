"""The release by a gripper (spec section 12): does the grasp hold the planned throw, when and how
does the ball leave the fingers (predicted from the plan), and the release mechanism a rollout
drives (the weld, the fingers, the cup) behind one small interface.

The hand's motion
-----------------
:func:`hand_motion` gives, at sample times of a plan, the tool point's position, velocity and
acceleration ``a_hand = J qdd + Jdot qd`` (``Jdot qd`` is ``dvel_dq @ qd`` of
:meth:`simthrow.model.kinematics.SerialChain.state`), the gripper frame's orientation (from the
holder body's pose, :func:`mujoco.mj_kinematics`), and the hand's angular velocity
``w = sum_k qd_k axis_k`` and acceleration ``dw/dt = sum_k (qdd_k axis_k + w_<k x qd_k axis_k)``
(``w_<k``: the part of w from the joints before k, which turn axis k).

The grasp hold check
--------------------
Two pads press the ball with N each (section 12). Per unit mass the pads must apply
``f = a_hand - g`` to the ball. Its part along the finger axis is taken by the pads' normal forces
(one pushes more than the other); its part D in the plane of the finger faces only by friction, at
most ``2 mu N``. The grasp holds while ``m |D| <= 2 mu N``, so the squeeze each pad needs is
``N_req = m |D| / (2 mu)``; :func:`grasp_check` reports its peak over the wind-up and where.

The finger release, predicted
-----------------------------
The creep. Held, the ball does not stay at the tool point in MuJoCo: a friction row's reference
acceleration is ``-b v_t`` on ``J qacc`` and leaves out ``Jdot qd`` (:mod:`simthrow.model.gripper`),
so the relative velocity settles at ``v_t = -P Jdot qd / b``: the held ball drifts against the
velocity-product part of the hand's acceleration, in the face plane (P projects onto it; along the
finger axis the pads' normal rows, which have a position term, hold it). Averaged over the two
pads, whose contact points lie either side of the ball's centre on the finger axis, the terms of
the ball's own spin and of the offset cancel, and ``Jdot qd`` is the tool point's. :func:`creep`
integrates it from the pads' taking the load to the command (``b = 2 / h_c`` at the fingers'
sub-step h_c = h / 16: 0.13-0.24 mm at a 1 ms step on the study arms, a quarter of that at 0.25
ms), and on to the slide's onset; the ball's offset s then enters the hold's demand below and the
state that flies. The slide starts from rest relative to the hand: the creep velocity is not
carried over.

After the open command at t_c the fingers start moving at ``t_s = t_c + latency`` and the pad force
falls as ``N(t) = F - kp (open_speed / 2) (t - t_s)`` (:mod:`simthrow.model.gripper`), reaching
zero at ``t_0 = t_s + 2 F / (kp open_speed)``. The ball sticks while ``m |D| <= 2 mu N(t)`` (D taken
at the crept offset); from
the first instant it does not, it slides over the pads. In the gripper frame (rotating with w) its
position s relative to the tool point obeys, in the face plane,

    s'' = -P [a_hand - g + (dw/dt) x s + w x (w x s) + 2 w x s'] - (2 mu N(t) / m) s' / |s'|

(kinetic friction against the sliding; at the onset, s' = 0, against the demand), with s held at 0
along the finger axis by the pads. Contact is lost at t_0, or earlier if the ball's centre passes
a pad's edge (half the pad's length along the approach axis, half its width across). The ball's
world state there, ``x = p + R s``, ``v = v_hand + w x R s + R s'``, is what flies
(:class:`FingerReleasePrediction`; the landing through the given flight model). For a hand on a
circle of radius R at speed v the slide is radial under ``a_c = v^2 / R``, as in section 12; with a
linear loss of squeeze the slide lasts ``tau = m a / (2 mu k)`` (k = kp open_speed / 2, a = |D|),
covers ``a tau^2 / 6`` and ends ``a tau / 2`` faster than the hand. What the prediction leaves out:
the finger's inertia and servo damping (the pads are taken to hold still until N = 0), the
contact's compliance (MuJoCo's pads, stepped at h / 16 with an impedance that starts at zero, sink
less than 1 um and let go within 0.55 ms of t_0 on the rig and the study arms at 0.15 m/s: the
prediction lands within 3.1 mm of MuJoCo's release at the validation's 1 ms step,
docs/gripper.md), the torsional friction, and the time step of the simulation (but for the creep,
which scales with the fingers' sub-step).

The release mechanism
---------------------
A rollout calls, for any mechanism (:class:`WeldRelease`, :class:`FingerRelease`,
:class:`CupRelease`):

- ``prepare(model, data)`` once, with the ball placed at the tool point and ``mj_forward`` done
  (the fingers and the cup keep the scene's weld on until ``hold_from`` [s], by default the motion
  start, so that the contacts take up their load at rest first: started without it, the ball
  slides in the first step before the pads press, and friction that barely holds a ball at rest
  cannot stop one that already slides);
- ``control(data, t)`` before each step that starts at trajectory time t (it writes the ctrl of
  the mechanism's own actuators and tracks the slip);
- ``command(data, t)`` at the open command (where the weld used to be switched off);
- at each step boundary from the command on (the command's own boundary included, before that
  step is taken), ``contact_lost(model, data)``; at the first True, ``state_at_loss(model, data, t)``
  gives the :class:`ReleaseState` that flies, and the arm's feedforward stops carrying the ball.

For the weld, ``command`` is exactly ``data.eq_active[weld] = 0``, ``contact_lost`` is True at once
and ``state_at_loss`` reads the ball at the command: today's release, unchanged. The fingers and the
cup call ``mj_forward`` in ``contact_lost`` (the contacts after ``mj_step`` are those of the step's
start), which also refreshes MuJoCo's solver warm start: the state is unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.errors import InputError, ModelError
from simthrow.flight.base import FlightModel
from simthrow.flight.vacuum import VACUUM
from simthrow.model.gripper import RELEASE_SUBSTEPS, CupNames, FingerNames, GripperSpec, contact_solref, friction_solref
from simthrow.model.kinematics import SerialChain

# --- the hand's motion ------------------------------------------------------------------------------

@dataclass(frozen=True)
class HandMotion:
    """The tool point and the gripper frame at times (N,) [s]: position, velocity, acceleration (N, 3)
    [m, m/s, m/s^2]; rotation (N, 3, 3): the gripper frame's axes (columns) in the world; omega,
    alpha (N, 3) [rad/s, rad/s^2]: the hand's angular velocity and acceleration in the world;
    velocity_product (N, 3) [m/s^2]: the part ``Jdot qd`` of the acceleration."""

    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    rotation: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    velocity_product: np.ndarray

    def __post_init__(self):
        for name in ("times", "position", "velocity", "acceleration", "rotation", "omega", "alpha",
                     "velocity_product"):
            getattr(self, name).setflags(write=False)

    def specific_force(self, gravity) -> np.ndarray:
        """``a_hand - g`` (N, 3) [m/s^2] in the world."""
        return self.acceleration - np.asarray(gravity, dtype=float)

    def in_frame(self, vectors) -> np.ndarray:
        """World vectors (N, 3) in the gripper frame."""
        return np.einsum("nji,nj->ni", self.rotation, vectors)


def hand_motion(model: mujoco.MjModel, chain: SerialChain, trajectory, times, frame_in_holder=None) -> HandMotion:
    """The hand's motion along ``trajectory`` (anything with ``sample(t) -> (q, qd, qdd)``) at
    ``times`` [s]; ``frame_in_holder`` (3, 3): the gripper frame in the site body's frame (identity
    when None)."""
    t = np.atleast_1d(np.asarray(times, dtype=float))
    q, qd, qdd = (np.atleast_2d(x) for x in trajectory.sample(t))
    st = chain.state(q, qd)
    vp = np.einsum("nck,nk->nc", st.dvel_dq, qd)
    acc = np.einsum("nck,nk->nc", st.jacobian, qdd) + vp
    w_k = qd[:, :, None] * st.axes  # (N, n, 3)
    omega = w_k.sum(axis=1)
    before = np.cumsum(w_k, axis=1) - w_k
    alpha = (qdd[:, :, None] * st.axes + np.cross(before, w_k)).sum(axis=1)
    frame = np.eye(3) if frame_in_holder is None else np.asarray(frame_in_holder, dtype=float)
    holder = int(model.site_bodyid[chain.site_id])
    data = mujoco.MjData(model)
    rot = np.empty((t.size, 3, 3))
    for i in range(t.size):
        data.qpos[:] = model.qpos0
        data.qpos[chain.qpos_adr] = q[i]
        mujoco.mj_kinematics(model, data)
        rot[i] = data.xmat[holder].reshape(3, 3) @ frame
    return HandMotion(times=t, position=st.position, velocity=st.velocity, acceleration=acc, rotation=rot,
                      omega=omega, alpha=alpha, velocity_product=vp)


FREE_PATH_HORIZON = 0.05
"""[s] How long after a contact loss the free ball's path relative to the hand is followed when the
finger axis is chosen (:func:`finger_frame_from_plan`); the part of the path within the pads'
reach counts."""

FREE_PATH_LOSSES = 5
"""Contact-loss instants, spread over the gripper's delay after the planned release, whose free
paths the finger axis is fitted to (:func:`finger_frame_from_plan`)."""


def finger_frame_from_plan(model: mujoco.MjModel, chain: SerialChain, trajectory,
                           gripper: GripperSpec | None = None) -> np.ndarray:
    """The gripper frame (3, 3) in the tool body's frame chosen from the plan's release.

    The finger axis is perpendicular to ``f = a_hand - g`` at the release, so that the whole load
    lies in the plane of the finger faces and both pads let go together: a load along the finger
    axis would press the ball onto one pad, which it would then ride as the pad opens. The approach
    axis is opposite f, the way the ball slides out, so that it slides along the pads' length.

    Within the plane perpendicular to f, the finger axis is the one along which the free ball
    strays least from the face plane after it leaves: the hand brakes and turns after the release,
    and a ball that drifts along the finger axis meets the trailing pad again. The free ball's path
    relative to the tool body (straight flight under gravity, the hand from the plan) is followed for
    :data:`FREE_PATH_HORIZON` after a contact loss at each of :data:`FREE_PATH_LOSSES` instants from
    the planned release to the release plus ``gripper``'s latency and loosening time (the planned
    release alone without a gripper), as long as it stays within half the pads' length of the tool
    point; the axis minimises the sum of its squared distances from the face plane (the smaller
    eigenvector of their 2 x 2 scatter in that plane). Where the path gives no direction (a planar
    arm, whose ball stays in the arm's plane), the axis is the one closest to the hand's angular
    velocity w, and other axes where w or f vanishes."""
    t_r = float(trajectory.release_time)
    mo = hand_motion(model, chain, trajectory, [t_r])
    rot = mo.rotation[0]  # the tool body's frame (identity gripper frame)
    w = rot.T @ mo.omega[0]
    f = rot.T @ (mo.acceleration[0] - np.asarray(model.opt.gravity, dtype=float))
    f_hat = f / np.linalg.norm(f) if np.linalg.norm(f) > 1e-9 else np.array([0.0, 0.0, 1.0])
    x = w - (w @ f_hat) * f_hat
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(f_hat, [0.0, 0.0, 1.0]) if abs(f_hat[2]) < 0.9 else np.cross(f_hat, [1.0, 0.0, 0.0])
    x = x / np.linalg.norm(x)
    z = -f_hat
    y = np.cross(z, x)
    rel = _free_paths(model, chain, trajectory, gripper)
    if rel.size:
        plane = np.column_stack([rel @ x, rel @ y])
        values, vectors = np.linalg.eigh(plane.T @ plane)
        if values[1] - values[0] > 1e-6 * max(values[1], 1e-300):  # the path picks a direction
            c = vectors[:, 0] if vectors[0, 0] >= 0 else -vectors[:, 0]
            x = c[0] * x + c[1] * y
            x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _free_paths(model: mujoco.MjModel, chain: SerialChain, trajectory, gripper: GripperSpec | None) -> np.ndarray:
    """Points (M, 3) [m] of the free ball's paths relative to the tool point, in the tool body's frame
    (:func:`finger_frame_from_plan`), within the pads' reach."""
    t_r = float(trajectory.release_time)
    delay = 0.0 if gripper is None else gripper.latency + gripper.loosening_time()
    reach = 0.5 * (gripper.pad_length if gripper is not None else GripperSpec.pad_length)
    end = float(trajectory.duration)
    losses = np.unique(np.minimum(t_r + np.linspace(0.0, delay, FREE_PATH_LOSSES), end))
    taus = np.linspace(0.0, FREE_PATH_HORIZON, 101)
    paths = [taus[t_l + taus <= end] for t_l in losses]  # each starts at tau = 0, the loss itself
    mo = hand_motion(model, chain, trajectory, np.concatenate([t_l + tau for t_l, tau in zip(losses, paths)]))
    gravity = np.asarray(model.opt.gravity, dtype=float)
    points, k = [], 0
    for tau in paths:
        part = slice(k, k + tau.size)
        rel = _free_ball_in_hand(mo.rotation[part], mo.position[part], mo.position[k], mo.velocity[k], tau, gravity)
        points.append(rel[np.linalg.norm(rel, axis=1) <= reach])
        k += tau.size
    return np.concatenate(points)


def _free_ball_in_hand(rotation, position, x, v, tau, gravity) -> np.ndarray:
    """(N, 3) [m] The free ball, leaving ``x`` with velocity ``v`` (world) and flying under
    ``gravity`` for ``tau`` (N,) [s], relative to the tool point ``position`` (N, 3) in the gripper
    frame ``rotation`` (N, 3, 3) at the same instants."""
    ball = x + v * tau[:, None] + 0.5 * gravity * tau[:, None] ** 2
    return np.einsum("nji,nj->ni", rotation, ball - position)


# --- the hold check ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class GraspCheck:
    """Whether a two-finger grasp holds the ball through a wind-up.

    needed_force [N]: the peak squeeze per pad ``m |D| / (2 mu)`` (module docstring); peak_time [s]:
    where; grip_force [N]: the gripper's; holds: needed_force <= grip_force; in_plane_peak [N]: the
    peak of ``m |D|``; axial_peak [N]: the peak of the part along the finger axis (taken by the
    normal forces: it must stay below 2 N); reason: why it does not hold, or "".
    """

    needed_force: float
    peak_time: float
    grip_force: float
    holds: bool
    in_plane_peak: float
    axial_peak: float
    reason: str

    def to_dict(self) -> dict:
        return {"needed_force": self.needed_force, "peak_time": self.peak_time, "grip_force": self.grip_force,
                "holds": self.holds, "in_plane_peak": self.in_plane_peak, "axial_peak": self.axial_peak,
                "reason": self.reason}


def grasp_check(motion: HandMotion, gripper: GripperSpec, ball_mass: float, gravity=(0.0, 0.0, -9.81)) -> GraspCheck:
    """The hold check of the module docstring over the samples of ``motion`` (the wind-up)."""
    f = motion.in_frame(motion.specific_force(gravity)) * float(ball_mass)
    in_plane = np.hypot(f[:, 1], f[:, 2])
    k = int(np.argmax(in_plane))
    needed = float(in_plane[k]) / (2.0 * gripper.friction)
    axial = float(np.max(np.abs(f[:, 0])))
    holds = needed <= gripper.grip_force and axial <= 2.0 * gripper.grip_force
    reason = ""
    if needed > gripper.grip_force:
        reason = (f"the grasp cannot hold the throw: at t = {motion.times[k]:.3f} s the ball needs "
                  f"{in_plane[k]:.2f} N of friction in the finger plane, a squeeze of {needed:.2f} N per pad at "
                  f"mu = {gripper.friction:g}, and {gripper.name} gives {gripper.grip_force:g} N")
    elif axial > 2.0 * gripper.grip_force:
        reason = f"the load along the finger axis ({axial:.2f} N) exceeds both pads' squeeze"
    return GraspCheck(needed_force=needed, peak_time=float(motion.times[k]), grip_force=gripper.grip_force,
                      holds=holds, in_plane_peak=float(in_plane[k]), axial_peak=axial, reason=reason)


# --- the prediction ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class FingerReleasePrediction:
    """The finger release predicted from the plan (module docstring). Times [s] on the trajectory's
    clock; vectors (3,) in the world [m, m/s]; slip_start_time: when the ball starts to slide (None if
    it never does before the loss); slide (3,) [m]: its displacement from the tool point at the loss;
    exit: "loosened" (the squeeze reached zero) or "pad edge"; landing (2,) [m] and flight_time [s];
    clears: whether the free ball leaves the pads without touching one again (a turning hand swings
    the trailing pad into the ball's straight path; the pads, following their opening ramp through
    the servo from the loss, must stay ahead of it until the ball is past their edges), and
    recontact_time [s] if not;
    hold_slip [m]: how far the held ball crept from the tool point before the command (the
    simulation's creep, module docstring; MuJoCo's counterpart is the release's ``slip``)."""

    command_time: float
    contact_loss_time: float
    slip_start_time: float | None
    ball_position: np.ndarray
    ball_velocity: np.ndarray
    hand_position: np.ndarray
    hand_velocity: np.ndarray
    velocity_difference: np.ndarray
    slide: np.ndarray
    exit: str
    landing: np.ndarray
    flight_time: float
    clears: bool = True
    recontact_time: float | None = None
    hold_slip: float = 0.0

    def to_dict(self) -> dict:
        def vec(x):
            return [float(v) for v in x]
        return {"clears": self.clears, "recontact_time": self.recontact_time,
                "command_time": self.command_time, "contact_loss_time": self.contact_loss_time,
                "slip_start_time": self.slip_start_time, "ball_position": vec(self.ball_position),
                "ball_velocity": vec(self.ball_velocity), "hand_position": vec(self.hand_position),
                "hand_velocity": vec(self.hand_velocity), "velocity_difference": vec(self.velocity_difference),
                "slide": vec(self.slide), "exit": self.exit, "landing": vec(self.landing),
                "flight_time": self.flight_time, "slip": self.hold_slip}


def predict_finger_release(model: mujoco.MjModel, chain: SerialChain, trajectory, gripper: GripperSpec,
                           frame_in_holder, ball_mass: float, command_time: float, *,
                           flight: FlightModel = VACUUM, dt: float = 1e-5, hold_from: float = 0.0,
                           creep_damping: float | None = None,
                           substeps: int = RELEASE_SUBSTEPS) -> FingerReleasePrediction:
    """Predict when, where and how fast the ball leaves the fingers after an open command at
    ``command_time`` [s] (module docstring), integrating the slide with step ``dt`` [s].

    hold_from [s]: when the pads took the ball's load (the creep runs from then on);
    creep_damping [1/s]: the friction rows' velocity feedback b of the simulation whose release is
    predicted (None: that of :func:`simthrow.model.gripper.friction_solref` at the fingers' sub-step,
    the model's timestep / ``substeps`` (:meth:`FingerRelease.advance`); ``math.inf``: no creep, a
    gripper whose friction holds without drifting)."""
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"prediction step must be positive, got {dt}")
    _check_substeps(substeps)
    b = (-friction_solref(float(model.opt.timestep) / substeps)[1] if creep_damping is None
         else float(creep_damping))
    if not b > 0:
        raise InputError(f"creep damping must be positive, got {creep_damping}")
    m = float(ball_mass)
    mu = gripper.friction
    gravity = np.asarray(model.opt.gravity, dtype=float)
    t_c = float(command_time)
    t_0 = t_c + gripper.latency + gripper.loosening_time()
    n = int(math.ceil((t_0 - t_c) / dt)) + 1
    ts = np.linspace(t_c, t_0, n)
    mo = hand_motion(model, chain, trajectory, ts, frame_in_holder)
    # The creep while the ball sticks: s' = -P Jdot qd / b in the face plane (module docstring).
    s_hold = creep(model, chain, trajectory, frame_in_holder, hold_from, t_c, b)
    s_stick = s_hold + _cumulative_trapezoid(ts, _creep_velocity(mo, b))
    # Stick: the first sample where the friction can no longer hold the ball where it is.
    f_frame = mo.in_frame(mo.specific_force(gravity))
    w_f = np.einsum("nji,nj->ni", mo.rotation, mo.omega)
    al_f = np.einsum("nji,nj->ni", mo.rotation, mo.alpha)
    d_stick = f_frame + np.cross(al_f, s_stick) + np.cross(w_f, np.cross(w_f, s_stick))
    demand = m * np.hypot(d_stick[:, 1], d_stick[:, 2])
    capacity = 2.0 * mu * gripper.pad_force(ts - t_c)
    slipping = np.flatnonzero(demand > capacity)
    exit_kind = "loosened"
    k_end = n - 1
    slip_start = None
    edge = np.array([np.inf, 0.5 * gripper.pad_width, 0.5 * gripper.pad_length])
    k0 = int(slipping[0]) if slipping.size else n - 1
    s = s_stick[k0].copy()  # relative position and velocity in the gripper frame; the slide starts
    sd = np.zeros(3)        # from rest relative to the hand (the creep velocity is not carried over)
    if slipping.size:
        slip_start = float(ts[k0])
        plane = np.array([0.0, 1.0, 1.0])
        for k in range(k0, n - 1):
            h = ts[k + 1] - ts[k]
            w = w_f[k]
            d = f_frame[k] + np.cross(al_f[k], s) + np.cross(w, np.cross(w, s)) + 2.0 * np.cross(w, sd)
            d *= plane
            fr = capacity[k] / m
            speed = float(np.linalg.norm(sd))
            if speed > 0.0:
                acc = -d - fr * sd / speed
            else:
                mag = float(np.linalg.norm(d))
                acc = -d * max(0.0, 1.0 - fr / mag) if mag > 0 else np.zeros(3)
            sd_new = sd + h * acc
            if speed > 0.0 and float(sd_new @ sd) < 0.0 and float(np.linalg.norm(d)) <= fr:
                sd_new = np.zeros(3)  # friction stops the slide within the step
            s = s + 0.5 * h * (sd + sd_new)
            sd = sd_new
            if np.any(np.abs(s) > edge):
                exit_kind = "pad edge"
                k_end = k + 1
                break
    rot = mo.rotation[k_end]
    rs = rot @ s
    x = mo.position[k_end] + rs
    v = mo.velocity[k_end] + np.cross(mo.omega[k_end], rs) + rot @ sd
    land = flight.landing(x, v)
    t_loss = float(ts[k_end])
    recontact = _recontact(model, chain, trajectory, gripper, frame_in_holder, t_loss, x, v, gravity,
                           0.0 if exit_kind == "loosened" else None)
    return FingerReleasePrediction(
        command_time=t_c, contact_loss_time=t_loss, slip_start_time=slip_start, ball_position=x,
        ball_velocity=v, hand_position=mo.position[k_end].copy(), hand_velocity=mo.velocity[k_end].copy(),
        velocity_difference=v - mo.velocity[k_end], slide=rs, exit=exit_kind,
        landing=np.asarray(land.point, dtype=float), flight_time=float(land.time),
        clears=recontact is None, recontact_time=recontact, hold_slip=float(np.linalg.norm(s_hold)))


def _check_substeps(substeps) -> None:
    """Raise InputError unless ``substeps`` (the fingers' sub-steps per step) is an integer >= 1."""
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise InputError(f"sub-steps must be an integer >= 1, got {substeps!r}")


def _creep_velocity(motion: HandMotion, b: float) -> np.ndarray:
    """(N, 3) The held ball's creep velocity relative to the hand, in the gripper frame [m/s]:
    ``-P Jdot qd / b`` in the face plane, none along the finger axis (module docstring)."""
    v = -motion.in_frame(motion.velocity_product) / b
    v[:, 0] = 0.0
    return v


def _cumulative_trapezoid(ts, v) -> np.ndarray:
    """(N, 3) The trapezoidal integral of v (N, 3) over the samples ts (N,) [s] up to each sample."""
    steps = 0.5 * np.diff(ts)[:, None] * (v[1:] + v[:-1])
    return np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])


CREEP_STEP = 1e-3
"""[s] Sample spacing of the creep integral over the hold (the creep velocity follows the plan's
velocities, smooth on that scale)."""


def creep(model: mujoco.MjModel, chain: SerialChain, trajectory, frame_in_holder, t_from: float, t_to: float,
          b: float) -> np.ndarray:
    """(3,) [m] How far the held ball creeps relative to the tool point, in the gripper frame,
    from ``t_from`` to ``t_to`` [s] under friction rows with velocity feedback ``b`` [1/s] (module
    docstring); zero when ``t_to <= t_from`` or b is infinite."""
    if not t_to > t_from or math.isinf(b):
        return np.zeros(3)
    ts = np.linspace(t_from, t_to, max(2, int(math.ceil((t_to - t_from) / CREEP_STEP)) + 1))
    return _cumulative_trapezoid(ts, _creep_velocity(hand_motion(model, chain, trajectory, ts, frame_in_holder), b))[-1]


def _recontact(model, chain, trajectory, gripper: GripperSpec, frame_in_holder, t_loss: float, x, v, gravity,
               gap0: float | None, dt: float = 2e-4, horizon: float = 0.5) -> float | None:
    """The first time [s] the free ball (from x, v at t_loss) touches a pad again, or None when it
    passes the pads first. Each pad face is taken at ``gap0`` [m] beyond the ball's surface at the
    loss (0 when the squeeze ran out; None: the ball left over the edge, nothing to check) and moves
    out as the finger, at rest at the loss, follows its ramp (half the gap speed) through the
    critically damped servo, up to the stroke."""
    if gap0 is None:
        return None
    ts = t_loss + np.arange(0.0, horizon, dt)
    mo = hand_motion(model, chain, trajectory, ts, frame_in_holder)
    tau = ts - t_loss
    rel = _free_ball_in_hand(mo.rotation, mo.position, x, v, tau, gravity)  # in the gripper frame
    r = _ball_radius_of(model)
    # each pad face: the finger, at rest at the loss, follows its target ramp through the critically
    # damped servo (natural frequency w0): (v/2) [tau - 2/w0 + (tau + 2/w0) exp(-w0 tau)], which
    # lags the ramp by the steady following error (kv / kp)(v/2) = (v/2) 2/w0
    rate = 0.5 * gripper.open_speed
    w0 = math.sqrt(gripper.servo_stiffness / gripper.finger_mass)
    follow = rate * (tau - 2.0 / w0 + (tau + 2.0 / w0) * np.exp(-w0 * tau))
    face = r + gap0 + np.clip(follow, 0.0, 0.5 * gripper.stroke - r)
    half = np.array([0.5 * gripper.pad_thickness, 0.5 * gripper.pad_width, 0.5 * gripper.pad_length])
    for sign in (-1.0, 1.0):
        centre = np.zeros((ts.size, 3))
        centre[:, 0] = sign * (face + half[0])
        dist = np.linalg.norm(np.maximum(np.abs(rel - centre) - half, 0.0), axis=1)
        # the sphere overlaps the pad box by more than 1 um
        hit = np.flatnonzero(dist < r - 1e-6)
        first = float(ts[hit[0]]) if hit.size else None
        if first is not None:
            return first
    return None


def _ball_radius_of(model: mujoco.MjModel, name: str = "ball") -> float:
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if g < 0:
        raise ModelError(f"the model has no ball geom named {name!r}")
    return float(model.geom_size[g, 0])


# --- the mechanisms ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class ReleaseState:
    """The ball when it leaves the hand, measured in the simulation.

    mechanism: "weld", "fingers" or "cup"; command_time, contact_loss_time [s]: the open command and
    the first step boundary without contact force (the weld: the command); contact_loss_estimate
    [s]: the instant the pad force reached zero, extrapolated linearly from the last two steps with
    force (the boundary itself for the weld); ball_position [m], ball_velocity [m/s],
    ball_angular_velocity [rad/s] (the world frame), hand_position, hand_velocity (the tool point);
    velocity_difference = ball_velocity - hand_velocity; slip [m]: the largest displacement of the
    ball relative to the hand from ``hold_from`` to the command. These are read at the step boundary
    ``contact_loss_time``, up to a step after the loss: the ball flies freely from the loss, so this
    is the state that flies. velocity_difference_at_estimate: ball - hand at
    ``contact_loss_estimate``, the ball's velocity taken back along its free flight (in vacuum) and
    the hand's interpolated between the step boundaries around it (on a hand braking at 50 m/s^2 a
    step of 1 ms moves the hand's velocity by 50 mm/s; the prediction's is at the loss itself).
    """

    mechanism: str
    command_time: float
    contact_loss_time: float
    contact_loss_estimate: float
    ball_position: np.ndarray
    ball_velocity: np.ndarray
    ball_angular_velocity: np.ndarray
    hand_position: np.ndarray
    hand_velocity: np.ndarray
    velocity_difference: np.ndarray
    slip: float
    velocity_difference_at_estimate: np.ndarray

    def to_dict(self) -> dict:
        def vec(x):
            return [float(v) for v in x]
        return {"mechanism": self.mechanism, "command_time": self.command_time,
                "contact_loss_time": self.contact_loss_time, "contact_loss_estimate": self.contact_loss_estimate,
                "ball_position": vec(self.ball_position), "ball_velocity": vec(self.ball_velocity),
                "ball_angular_velocity": vec(self.ball_angular_velocity), "hand_position": vec(self.hand_position),
                "hand_velocity": vec(self.hand_velocity), "velocity_difference": vec(self.velocity_difference),
                "velocity_difference_at_estimate": vec(self.velocity_difference_at_estimate), "slip": self.slip}


RELEASE_WINDOW = 0.1
"""[m] How far the ball centre may be from the tool point while the fingers hold it or let it go
(:meth:`FingerRelease.advance`): as far as the rollout watches for the gripper catching it again
(:data:`simthrow.simulate.rollout.RECONTACT_DISTANCE`)."""


def _id(model, objtype, name: str, what: str) -> int:
    i = mujoco.mj_name2id(model, objtype, name)
    if i < 0:
        raise ModelError(f"the model has no {what} named {name!r}")
    return i


class _Mechanism:
    """What every mechanism shares: the ball's centre, the tool point, the slip before the command."""

    name = ""

    def __init__(self, model: mujoco.MjModel, *, ball_body: str = "ball", site: str = "tool",
                 weld: str | None = "grip", hold_from: float = 0.0):
        self.ball = _id(model, mujoco.mjtObj.mjOBJ_BODY, ball_body, "ball body")
        jnt = int(model.body_jntadr[self.ball])
        if model.body_jntnum[self.ball] != 1 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ModelError(f"ball body {ball_body!r} needs exactly one free joint")
        self.qadr = int(model.jnt_qposadr[jnt])
        self.vadr = int(model.jnt_dofadr[jnt])
        self.com = model.body_ipos[self.ball].copy()
        self.site = _id(model, mujoco.mjtObj.mjOBJ_SITE, site, "site")
        self.holder = int(model.site_bodyid[self.site])
        self.weld = None if weld is None else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, weld)
        if self.weld is not None and self.weld < 0:
            self.weld = None
        self.hold_from = float(hold_from)
        self.command_time: float | None = None
        self._ref: np.ndarray | None = None
        self.slip = 0.0
        self._jac = np.zeros((3, model.nv))

    def ball_state(self, data: mujoco.MjData) -> tuple:
        """Centre position (3,), velocity (3,) and angular velocity (3,) of the ball, world frame."""
        rot = data.xmat[self.ball].reshape(3, 3)
        w = rot @ data.qvel[self.vadr + 3:self.vadr + 6]
        arm = rot @ self.com
        return data.xpos[self.ball] + arm, data.qvel[self.vadr:self.vadr + 3] + np.cross(w, arm), w

    def hand_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
        """Tool point position (3,) and velocity (3,) in the world (kinematics must be current)."""
        mujoco.mj_jacSite(model, data, self._jac, None, self.site)
        return data.site_xpos[self.site].copy(), self._jac @ data.qvel

    def _track_slip(self, data: mujoco.MjData, t: float) -> None:
        if self.command_time is not None or t < self.hold_from:
            return
        rot = data.xmat[self.holder].reshape(3, 3)
        rel = rot.T @ (self.ball_state(data)[0] - data.xpos[self.holder])
        if self._ref is None:
            self._ref = rel
        self.slip = max(self.slip, float(np.linalg.norm(rel - self._ref)))

    def prepare(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.command_time = None
        self._ref = None
        self.slip = 0.0

    def control(self, data: mujoco.MjData, t: float) -> None:
        self._track_slip(data, t)

    def command(self, data: mujoco.MjData, t: float) -> None:
        self.command_time = float(t)

    def advance(self, model: mujoco.MjModel, data: mujoco.MjData, t: float) -> None:
        """One simulation step from trajectory time t [s]: ``control``, then ``mj_step``."""
        self.control(data, t)
        mujoco.mj_step(model, data)

    def _state(self, model, data, t: float, estimate: float, hand_before=None) -> ReleaseState:
        """The ReleaseState at the boundary t [s]; ``hand_before`` (the hand's velocity (3,) a step
        earlier) gives the speed difference at ``estimate`` too (:class:`ReleaseState`)."""
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        p, v, w = self.ball_state(data)
        hp, hv = self.hand_state(model, data)
        at_estimate = v - hv
        h = float(model.opt.timestep)
        if hand_before is not None and t - estimate > 0.0:
            back = t - estimate  # the ball flew freely over it
            v_est = v - np.asarray(model.opt.gravity, dtype=float) * back
            hv_est = hv + (np.asarray(hand_before, dtype=float) - hv) * (back / h)
            at_estimate = v_est - hv_est
        return ReleaseState(mechanism=self.name, command_time=float(self.command_time or 0.0),
                            contact_loss_time=float(t), contact_loss_estimate=float(estimate),
                            ball_position=p.copy(), ball_velocity=v.copy(), ball_angular_velocity=w.copy(),
                            hand_position=hp, hand_velocity=hv, velocity_difference=v - hv, slip=self.slip,
                            velocity_difference_at_estimate=at_estimate)


class WeldRelease(_Mechanism):
    """Today's release: the weld ``grip`` is switched off at the command and the ball flies at once."""

    name = "weld"

    def __init__(self, model: mujoco.MjModel, **kw):
        super().__init__(model, **kw)
        if self.weld is None:
            raise ModelError("the model has no weld equality to release the ball")

    def command(self, data: mujoco.MjData, t: float) -> None:
        super().command(data, t)
        data.eq_active[self.weld] = 0

    def contact_lost(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return self.command_time is not None

    def state_at_loss(self, model: mujoco.MjModel, data: mujoco.MjData, t: float) -> ReleaseState:
        return self._state(model, data, t, t)


class _ContactRelease(_Mechanism):
    """A release by contacts between the ball and some geoms: lost when no contact force is left."""

    def __init__(self, model: mujoco.MjModel, geoms, ball_geom: str, **kw):
        super().__init__(model, **kw)
        self.geoms = {_id(model, mujoco.mjtObj.mjOBJ_GEOM, g, "geom") for g in geoms}
        self.ball_geom = _id(model, mujoco.mjtObj.mjOBJ_GEOM, ball_geom, "ball geom")
        self._force = np.zeros(6)
        self._history: list = []

    def prepare(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().prepare(model, data)
        self._history = []

    def control(self, data: mujoco.MjData, t: float) -> None:
        # The weld (if the scene has one) holds the ball while the contacts take up their load, and
        # lets go at ``hold_from``: from then on only the contacts hold it.
        if self.weld is not None and t >= self.hold_from and data.eq_active[self.weld]:
            data.eq_active[self.weld] = 0
        super().control(data, t)

    def _ball_and_mine(self, geom1: int, geom2: int) -> bool:
        """Whether the geoms are the ball and one of the mechanism's."""
        pair = {int(geom1), int(geom2)}
        return self.ball_geom in pair and bool(pair & self.geoms)

    def contact_force(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Sum of the normal forces [N] between the ball and the mechanism's geoms (contacts current)."""
        total = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            if c.efc_address < 0:
                continue
            if self._ball_and_mine(c.geom1, c.geom2):
                mujoco.mj_contactForce(model, data, i, self._force)
                total += max(0.0, float(self._force[0]))
        return total

    def any_contact_force(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Sum of the normal forces [N] of every contact of the ball (contacts current)."""
        total = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            if c.efc_address >= 0 and self.ball_geom in (int(c.geom1), int(c.geom2)):
                mujoco.mj_contactForce(model, data, i, self._force)
                total += max(0.0, float(self._force[0]))
        return total

    def contact_lost(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        mujoco.mj_forward(model, data)
        force = self.contact_force(model, data)
        self._history = (self._history + [(float(data.time), force, self.hand_state(model, data)[1])])[-3:]
        return force <= 0.0

    def state_at_loss(self, model: mujoco.MjModel, data: mujoco.MjData, t: float) -> ReleaseState:
        estimate = t
        h = float(model.opt.timestep)
        hand_before = None
        if len(self._history) >= 2:
            hand_before = self._history[-2][2]
        if len(self._history) >= 3:
            f0, f1 = self._history[-3][1], self._history[-2][1]
            if f0 > f1 > 0:  # falling force: where its line through the last two steps reaches zero
                estimate = t - h + min(h, h * f1 / (f0 - f1))
        return self._state(model, data, t, estimate, hand_before)


class FingerRelease(_ContactRelease):
    """The two-finger gripper of :func:`simthrow.model.gripper.add_fingers`: closed with the squeeze
    until the command, then both targets ramp open at half the gap speed after the latency.

    While it holds the ball (until the ball is :data:`RELEASE_WINDOW` from the tool point),
    ``advance`` splits each step into ``substeps`` (by default
    :data:`simthrow.model.gripper.RELEASE_SUBSTEPS`) with the pad contacts' parameters of the
    sub-step; the arm's controls are held over the whole step as before."""

    name = "fingers"

    def __init__(self, model: mujoco.MjModel, names: FingerNames, gripper: GripperSpec, *,
                 substeps: int = RELEASE_SUBSTEPS, **kw):
        super().__init__(model, names.pads, names.ball_geom, **kw)
        _check_substeps(substeps)
        self.gripper = gripper
        self.acts = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator") for a in names.actuators])
        self.jq = np.array([model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")] for j in names.joints])
        self.closed = -gripper.squeeze_offset
        self.open = float(model.actuator_ctrlrange[self.acts[0], 1])
        self.h = float(model.opt.timestep)
        self.substeps = substeps
        self.pairs = np.array([i for i in range(model.npair)
                               if self._ball_and_mine(model.pair_geom1[i], model.pair_geom2[i])], dtype=int)
        self._sub_solref = (contact_solref(self.h / substeps), friction_solref(self.h / substeps))

    def prepare(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().prepare(model, data)
        data.qpos[self.jq] = 0.0  # the pads touch the ball
        data.ctrl[self.acts] = self.closed
        mujoco.mj_forward(model, data)

    def target(self, t: float) -> float:
        """[m] Each finger's commanded position at time t [s] (continuous ramp)."""
        if self.command_time is None:
            return self.closed
        tau = t - self.command_time - self.gripper.latency
        return min(self.open, self.closed + 0.5 * self.gripper.open_speed * max(tau, 0.0))

    def control(self, data: mujoco.MjData, t: float, dt: float | None = None) -> None:
        super().control(data, t)
        # held over the step (of dt, by default the model's): its middle is the step average of the ramp
        data.ctrl[self.acts] = 0.5 * (self.target(t) + self.target(t + (self.h if dt is None else dt)))

    def gripping(self, data: mujoco.MjData) -> bool:
        """Whether the fingers hold the ball or are letting it go: the ball centre within
        :data:`RELEASE_WINDOW` of the tool point (positions of the last kinematics)."""
        return float(np.linalg.norm(data.xpos[self.ball] - data.site_xpos[self.site])) <= RELEASE_WINDOW

    def advance(self, model: mujoco.MjModel, data: mujoco.MjData, t: float) -> None:
        """One step of the model's timestep h from t [s]; while :meth:`gripping`, as ``substeps``
        sub-steps of h / substeps, each with its own finger control, and the pad contacts' solref
        of that sub-step (:func:`simthrow.model.gripper.contact_solref`, ``friction_solref``)."""
        if self.substeps == 1 or not self.gripping(data):
            super().advance(model, data, t)
            return
        hc = self.h / self.substeps
        solref = model.pair_solref[self.pairs].copy()
        solreffriction = model.pair_solreffriction[self.pairs].copy()
        try:
            model.opt.timestep = hc
            model.pair_solref[self.pairs], model.pair_solreffriction[self.pairs] = self._sub_solref
            for i in range(self.substeps):
                self.control(data, t + i * hc, hc)
                mujoco.mj_step(model, data)
        finally:
            model.opt.timestep = self.h
            model.pair_solref[self.pairs] = solref
            model.pair_solreffriction[self.pairs] = solreffriction


class CupRelease(_ContactRelease):
    """The open cup of :func:`simthrow.model.gripper.add_cup`: passive, the command does nothing; the
    ball is lost when no cup geom pushes it any more."""

    name = "cup"

    def __init__(self, model: mujoco.MjModel, names: CupNames, **kw):
        super().__init__(model, names.geoms, names.ball_geom, **kw)

    def contact_lost(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        lost = super().contact_lost(model, data)
        return lost and self.command_time is not None
