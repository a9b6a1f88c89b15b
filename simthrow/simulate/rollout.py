"""A throw in MuJoCo: the arm follows a planned trajectory through its motors, carrying the ball in
the weld ``grip``; the weld lets go at the release instant; the ball flies until its centre crosses
the landing plane z = 0 going down.

Scene
-----
The model simulated is the arm's throwing scene (:func:`simthrow.model.scene.build_scene`: the arm,
the free ball on its end-effector site, the weld ``grip`` whose solref follows the timestep
simulated, motors on the chain joints). The caller builds it once, after the timestep and integrator
are known, and passes it as ``scene=``.

Control (computed torque, zero-order hold)
------------------------------------------
Once per timestep h, at the start of step k (trajectory time t_k), the motors get

    tau_k = ID(q_ref(t_k + h/2), qd_ref(t_k + h/2), qdd_k) + M_k (kp e_k + kd edot_k)

held constant over the step. The feedforward ID is the inverse dynamics of the arm *carrying the
ball rigidly* (until the release step; of the bare arm after it), evaluated at the reference state in
the middle of the step with ``qdd_k = (qd_ref(t_k + h) - qd_ref(t_k)) / h``, the step-average of the
reference acceleration: a constant torque equal to it changes the joint speed over the step by what
the reference does. ``e_k = q_ref(t_k) - q_k`` and ``edot_k`` are the tracking errors at the step
start and ``M_k`` the mass matrix (arm plus held ball) at the reference, so the gains are those of a
unit-inertia double integrator on every joint: natural frequency ``Gains.frequency``, damping ratio
``Gains.damping``.

The rigid-ball inverse dynamics (:class:`simthrow.simulate.dynamics.InverseDynamics`, which also gives the
torque report) is ``mj_inverse`` of a copy of the model whose holder link carries the ball's mass
and inertia lumped in, with the weld off so the ball's own free joint decouples. The weld itself
is soft, so the ball really lags the site by a few micrometres; that difference is left to the
feedback (and shows as the ball-versus-site error at release).

Release
-------
Trajectory time and simulation time are aligned so that the planned release time t_R falls exactly
on a step boundary: the rollout starts ``K`` steps before t_R (at t_R - K h <= -settle, the arm at
rest at the start pose with the ball already in the grip), the weld is switched off
(``data.eq_active``) at the start of step K, and that whole step and every later one are free
flight. The ball state recorded at index K is the release state.

A release at another instant t_a (a gripper's latency and jitter, :mod:`simthrow.simulate.release`)
splits the step that contains it: with the weld on, MuJoCo steps the fraction ``f = t_a - t_k`` of
the step (``model.opt.timestep`` set to f), the weld is switched off and the ball's state taken
there, then the remaining ``h - f`` is stepped. The control is that of step k with the held ball's
feedforward for the first part and the bare arm's for the rest (as after a release on a step
boundary; the feedback is the step start's). The release is then exact to the integrator's
accuracy, not quantised to the timestep: snapping t_a to the nearest boundary instead would make an
error of up to h/2 = 0.5 ms, 2.5 cm on the 6R's farthest throw (about 5 cm per ms). The rows stay
on the regular grid; ``release_index`` is the row at the start of the split step and
``release_time`` is t_a. The grid (and every number of a release at t_R) is unchanged.

Other controllers
-----------------
``controller=PositionControl(...)`` replaces computed torque by the robot's own interface: the
trajectory sampled at the controller rate and tracked by joint position servos
(:mod:`simthrow.simulate.control`). ``release_on_state`` lets go when the measured joints reach the
release state instead of at a time: at the start of each step the projection
``s = qdot_R . (q - q_R) / |qdot_R|^2`` [s] and its rate are extrapolated, and the step is split
where s is predicted to cross zero.

Landing
-------
After the release the only force on the ball is gravity (its geoms collide with nothing), and RK4
integrates constant acceleration exactly, so within the step in which the ball centre crosses z = 0
downward its path is the parabola from the step-start state: the crossing time solves
``z0 + vz tau + gz tau^2 / 2 = 0`` and the landing point is that parabola's (x, y) at tau. (Linear
interpolation between the step ends would be wrong by up to g h^2 / 8 in height.) In air (the model
has a fluid density or viscosity) the path is not a parabola: the crossing is found on the cubic
Hermite interpolant of the step ends instead (:mod:`simthrow.simulate.crossing`).

Every step is checked: any MuJoCo warning or a non-finite state raises SimulationError at once.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from simthrow.errors import InputError, ModelError, SimthrowError, SimulationError
from simthrow.export.stream import sample_stream
from simthrow.model.arm import Arm
from simthrow.model.motors import chain_motors
from simthrow.model.rotations import quat_to_mat
from simthrow.model.scene import INTEGRATORS, BallScene, ThrowScene  # noqa: F401 (INTEGRATORS: re-exported)
from simthrow.simulate.control import StreamServo
from simthrow.simulate.crossing import hermite_crossing
from simthrow.simulate.dynamics import InverseDynamics
from simthrow.simulate.grasp import RELEASE_WINDOW
from simthrow.trajectory.throw import ThrowTrajectory

if TYPE_CHECKING:  # the export stage imports this module at run time
    from simthrow.export.stream import SampledTrajectory

_RESIDUAL_TOL = 1e-9  # [m, rad] weld residual allowed at the start (the ball is placed in the grip)
_FREE_FLIGHT_TOL = 1e-9  # [m/s] a free ball's velocity change over a step may differ from g h by this much


@dataclass(frozen=True)
class Gains:
    """Feedback of the computed-torque law, per joint of unit inertia: natural frequency [rad/s] and
    damping ratio. ``kp = frequency^2`` [1/s^2], ``kd = 2 damping frequency`` [1/s]."""

    frequency: float = 60.0
    damping: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.frequency) and self.frequency >= 0):
            raise SimthrowError(f"feedback frequency must be finite and >= 0, got {self.frequency}")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise SimthrowError(f"feedback damping ratio must be finite and >= 0, got {self.damping}")

    @property
    def kp(self) -> float:
        return self.frequency ** 2

    @property
    def kd(self) -> float:
        return 2.0 * self.damping * self.frequency


@dataclass(frozen=True, eq=False)
class Rollout:
    """A simulated throw, one row per recorded state (T rows, one per step boundary).

    model: the MjModel simulated (``qpos`` rows are its states); timestep [s]; times (T,):
    trajectory time [s] of each state (the arm rests at its start pose for t < 0;
    ``times[release_index]`` is the release time); qpos (T, nq), qvel (T, nv): the full MuJoCo state;
    ctrl (T, nu): the control applied over the step that starts at that state (the last row is the
    control the controller would apply next); joint_torque (T, n): the torque [N m] the motors apply
    to each chain joint over that step (``gear * gain * ctrl``, clamped to the actuators' force
    ranges); q_ref, qd_ref (T, n): the planned joint positions [rad] and speeds [rad/s] at those times.

    Release: ``release_time`` [s] and ``release_index``, the row at the start of the step in which
    the weld lets go (at that row itself unless the release splits that step); the chain's joint
    state (``release_joint_q``, ``release_joint_qd``) and the ball's free-joint state
    (``release_ball_qpos`` (7,), ``release_ball_qvel`` (6,)) at that instant; the ball centre's
    position [m] and velocity [m/s] there (``ball_release_*``), the site's (``site_release_*``, from
    the simulated joint state).
    Landing: ``landing_time`` [s] (trajectory time), ``landing_point`` (2,) [m] on z = 0,
    ``landing_index``: the row at the start of the step in which the ball lands.
    """

    model: mujoco.MjModel = field(repr=False)
    timestep: float
    times: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    joint_torque: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    release_index: int
    release_time: float
    ball_release_position: np.ndarray
    ball_release_velocity: np.ndarray
    site_release_position: np.ndarray
    site_release_velocity: np.ndarray
    landing_index: int
    landing_time: float
    landing_point: np.ndarray | None
    joint_names: tuple
    qpos_adr: np.ndarray = field(repr=False)
    dof_adr: np.ndarray = field(repr=False)
    ball_qpos_adr: int = field(repr=False)
    ball_dof_adr: int = field(repr=False)
    release_joint_q: np.ndarray | None = field(default=None, repr=False)
    release_joint_qd: np.ndarray | None = field(default=None, repr=False)
    release_ball_qpos: np.ndarray | None = field(default=None, repr=False)
    release_ball_qvel: np.ndarray | None = field(default=None, repr=False)
    contacts: tuple = ()
    release_state: Any = field(default=None, repr=False)
    first_contact_loss: float | None = None
    recontacts: tuple = ()

    @property
    def landed(self) -> bool:
        """True when the ball came down to the landing plane (a :class:`NoLandingError` carries a
        rollout whose ball did not)."""
        return self.landing_point is not None

    @property
    def q(self) -> np.ndarray:
        """Chain joint positions (T, n) [rad]."""
        return self.qpos[:, self.qpos_adr]

    @property
    def qd(self) -> np.ndarray:
        """Chain joint speeds (T, n) [rad/s]."""
        return self.qvel[:, self.dof_adr]

    @property
    def ball_position(self) -> np.ndarray:
        """Ball body origin (T, 3) [m] (the centre for a ball whose centre of mass is its origin)."""
        return self.qpos[:, self.ball_qpos_adr:self.ball_qpos_adr + 3]

    @property
    def release_q(self) -> np.ndarray:
        """Simulated joint positions (n,) [rad] at the release."""
        return self.q[self.release_index] if self.release_joint_q is None else self.release_joint_q

    @property
    def release_qd(self) -> np.ndarray:
        """Simulated joint speeds (n,) [rad/s] at the release (inside the step that starts at
        ``release_index`` when the release splits that step)."""
        return self.qd[self.release_index] if self.release_joint_qd is None else self.release_joint_qd

    @property
    def n_steps(self) -> int:
        return len(self.times) - 1


def _ball_centre_state(ball: BallScene, qpos: np.ndarray, qvel: np.ndarray) -> tuple:
    """Ball centre position and velocity in the world from the free joint's qpos (7,) and qvel (6,)."""
    rot = quat_to_mat(qpos[3:7])
    return qpos[:3] + rot @ ball.com, qvel[:3] + rot @ np.cross(qvel[3:6], ball.com)


def _ball_centre_z(ball: BallScene, qpos: np.ndarray) -> float:
    """Height [m] of the ball centre from the full qpos."""
    adr = ball.qpos_adr
    z = float(qpos[adr + 2])
    if ball.com.any():
        z += float(quat_to_mat(qpos[adr + 3:adr + 7])[2] @ ball.com)
    return z


def _crossing(z0: float, vz: float, gz: float, h: float) -> float:
    """Time in [0, h] at which z0 + vz t + gz t^2 / 2 first reaches 0 going down (z0 > 0)."""
    a, b, c = 0.5 * gz, vz, z0
    if a == 0.0:
        return min(max(-c / b, 0.0), h) if b < 0.0 else h
    sq = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
    qq = -0.5 * (b + math.copysign(sq, b))  # numerically stable roots of a t^2 + b t + c: qq/a, c/qq
    roots = [qq / a] + ([c / qq] if qq != 0.0 else [])
    inside = [r for r in roots if -1e-12 <= r <= h * (1 + 1e-9)]
    if not inside:  # rounding at the step ends
        return h
    return min(max(min(inside), 0.0), h)


RECONTACT_DISTANCE = RELEASE_WINDOW
"""[m] After a release mechanism first loses the ball, the rollout watches for the gripper catching
it again (a cup the ball is pressed back into, a pad swinging into its path) until the ball centre is
this far from the tool point; the release that flies is the last loss before that."""


class RecatchWatch:
    """After a release mechanism first loses the ball: whether the gripper catches it again, and
    when the ball is out of its reach (:data:`RECONTACT_DISTANCE`). ``recontacts``: the instants it
    caught the ball [s]; ``touching``: whether it holds it now; ``watching``: still in reach."""

    def __init__(self, gravity, h: float, free_flight: bool = True):
        self.gravity_step = np.asarray(gravity, dtype=float) * float(h)
        self.free_flight = free_flight
        self.watching = True
        self.touching = False
        self.recontacts: list[float] = []

    def update(self, lost: bool, v_now, v_prev, gap: float, t: float) -> bool:
        """One step boundary at t [s]: ``lost``, whether the mechanism's contacts are off; the ball's
        velocity (3,) [m/s] now and a step before; ``gap`` [m], the ball centre's distance from the tool
        point. True when the gripper has just let go of the ball again: that release flies."""
        # In vacuum (free_flight) a free ball's velocity changes by exactly g h over a step (RK4
        # integrates a constant acceleration exactly): anything else is a touch within the step, which
        # the contact forces at the step ends may not show.
        dv = v_now - v_prev - self.gravity_step
        hit = self.free_flight and float(np.max(np.abs(dv))) > _FREE_FLIGHT_TOL
        if (hit or not lost) and not self.touching:  # the gripper caught the ball again
            self.touching = True
            self.recontacts.append(float(t))
        if lost and self.touching:  # and let go of it again: this is the release that flies
            self.touching = False
            return True
        if lost and gap > RECONTACT_DISTANCE:
            self.watching = False  # out of the gripper's reach for good
        return False


FEEDFORWARDS = ("midpoint", "start")
"""Where the feedforward is evaluated: "midpoint" (the default; reference state in the middle of the
step, step-average acceleration) or "start" (reference state and acceleration at the step start, the
naive zero-order hold; kept to measure the difference, see docs/validation.md)."""


def simulate(arm: Arm, trajectory: ThrowTrajectory | SampledTrajectory, *, scene: ThrowScene,
             release_offset: int = 0,
             gains: Gains = Gains(), feedforward: str = "midpoint", settle: float = 0.05,
             max_flight: float = 10.0, release_time: float | None = None, controller=None, stream=None,
             release_on_state: bool = False, mechanism=None) -> Rollout:
    """Execute ``trajectory`` in the arm's throwing scene and throw the ball.

    scene: the scene to simulate (:func:`simthrow.model.scene.build_scene` of this arm, with the
    timestep and integrator of the run); the caller builds it once per run.

    The arm rests at the start pose for at least ``settle`` [s] before the motion starts; the weld is
    switched off at the release step, or ``release_offset`` steps later (negative: earlier; for tests
    of the timing), or at the trajectory time ``release_time`` [s] (any instant: the step that
    contains it is split, see the module docstring); the rollout ends at the first step boundary at
    which the ball has landed and the trajectory is over. ``max_flight`` [s]: how long after the
    release the ball may take to land.

    controller: None for computed torque (the module docstring), or a
    :class:`simthrow.simulate.control.PositionControl`: the trajectory sampled at its rate (or the
    given ``stream``, a :class:`simthrow.export.stream.Stream`) tracked by joint position servos.
    release_on_state: let go when the measured joints reach the release state (module docstring).
    mechanism: None for the weld switched off at the release step (the default), or a release
    mechanism of :mod:`simthrow.simulate.grasp` (the fingers or the cup of a scene made by
    :func:`simthrow.model.scene.with_gripper`): ``prepare`` once the ball is placed, ``control``
    before every step, ``command`` at the start of the release step (the planned instant, or
    ``release_offset`` steps from it), or at ``release_time`` (any instant: the mechanism's own
    control follows the command within the step, as the fingers' ramp does), and from then on
    ``contact_lost`` at every step boundary;
    the first boundary at which it is True is the release (``release_index``, ``release_time``,
    ``release_state``: the mechanism's :class:`simthrow.simulate.grasp.ReleaseState`). The
    feedforward carries the ball until then. Should the gripper touch the ball again before it is
    :data:`RECONTACT_DISTANCE` away (``recontacts``: the instants it does), the release is the last loss
    (``first_contact_loss`` keeps the first; the feedforward stays the bare arm's from the first).
    With computed torque only; the contact loss is read at step boundaries.

    Raises SimulationError on any MuJoCo warning, a non-finite state, or a ball that does not land;
    ModelError if the arm cannot be made a throwing scene (:func:`simthrow.model.scene.find_ball`).
    """
    if trajectory.n != arm.n:
        raise SimthrowError(f"the trajectory has {trajectory.n} joints, arm {arm.name!r} has {arm.n}")
    if not (math.isfinite(settle) and settle >= 0):
        raise SimthrowError(f"settle time must be finite and >= 0, got {settle}")
    if not (math.isfinite(max_flight) and max_flight > 0):
        raise SimthrowError(f"max_flight must be finite and positive, got {max_flight}")
    if feedforward not in FEEDFORWARDS:
        raise SimthrowError(f"unknown feedforward {feedforward!r}; use one of {', '.join(FEEDFORWARDS)}")
    if release_time is not None and (release_offset or release_on_state):
        raise InputError("give a release time, a release offset or release_on_state, not several")
    if release_time is not None and not math.isfinite(float(release_time)):
        raise InputError(f"release time must be finite, got {release_time}")
    if mechanism is not None and (controller is not None or release_on_state):
        raise InputError("a release mechanism is commanded with computed torque: no controller or release "
                         "on the state with it")
    if scene.arm is not arm and scene.chain.joint_names != arm.joint_names:
        raise InputError(f"the scene was built for arm {scene.arm.name!r}, not for {arm.name!r}")
    model = scene.model
    h = float(model.opt.timestep)
    ball = scene.ball
    chain = scene.chain
    inv = InverseDynamics(scene)
    servo = None
    if controller is None:
        motors = scene.motors if scene.motors is not None else chain_motors(model, chain)  # raises for non-motors
        act_ids = motors.ids
    else:
        if stream is None:
            stream = sample_stream(trajectory, controller.rate)
        drive = scene.drive
        assert drive is not None  # every ThrowScene is finished with its drive (simthrow.model.scene)
        servo = StreamServo(controller, stream, model, chain, inv, drive)
        act_ids = servo.ids
    qadr, vadr = chain.qpos_adr, chain.dof_adr
    bq, bv = ball.qpos_adr, ball.dof_adr
    t_r = float(trajectory.release_time)

    # Step k starts at trajectory time t_r + (k - k_release) h: the planned release is a step boundary.
    k_release = int(math.ceil((t_r + settle) / h - 1e-9))
    split = 0.0  # [s] part of step k_free before the release (0: the release is at its start)
    if release_time is None:
        k_free = k_release + int(release_offset)
    else:
        x = k_release + (float(release_time) - t_r) / h
        k_free = int(math.floor(x + 1e-9))
        split = (x - k_free) * h if x - k_free > 1e-9 else 0.0
    if k_free < 0:
        raise SimthrowError(f"the release at t = {t_r + (k_free - k_release) * h:.4f} s falls before the rollout "
                            f"starts ({-settle:g} s before the motion); give a larger settle time")
    k_end_traj = k_release + int(math.ceil((trajectory.duration - t_r) / h - 1e-9))
    k_max = max(k_end_traj, k_free + int(math.ceil(max_flight / h)))
    if release_on_state:
        k_free = k_max + 1  # not known yet
    times = t_r + (np.arange(k_max + 1) - k_release) * h

    # Reference at the step starts (feedback) and the feedforward state of each step.
    q_ref, qd_ref, qdd_ref = trajectory.sample(times)
    if feedforward == "midpoint":
        q_ff, qd_ff, _ = trajectory.sample(times + 0.5 * h)
        qdd_ff = np.zeros_like(qd_ref)
        qdd_ff[:-1] = (qd_ref[1:] - qd_ref[:-1]) / h
    else:
        q_ff, qd_ff, qdd_ff = q_ref, qd_ref, qdd_ref

    data = mujoco.MjData(model)
    scene.initial_state(data)  # the joints off the chain where the scene holds them
    data.qpos[qadr] = q_ref[0]
    data.qvel[:] = 0.0
    mujoco.mj_kinematics(model, data)
    pos, quat = ball.held_pose(data)
    data.qpos[bq:bq + 3] = pos
    data.qpos[bq + 3:bq + 7] = quat
    mujoco.mj_forward(model, data)
    _check_grip_residual(data, ball)
    if mechanism is not None:
        mechanism.prepare(model, data)
    contacts = ContactLog(model, ball)
    contacts.record(data, times[0])

    rows = k_max + 1
    qpos_log = np.empty((rows, model.nq))
    qvel_log = np.empty((rows, model.nv))
    ctrl_log = np.zeros((rows, model.nu))
    torque_log = np.empty((rows, arm.n))
    kp, kd = gains.kp, gains.kd
    gravity = model.opt.gravity.copy()
    in_air = model.opt.density > 0 or model.opt.viscosity > 0  # MuJoCo's fluid forces act on the ball
    # Set by let_go below, a closure whose assignments mypy cannot follow: hence Any, not Optional.
    ball_release: Any = None
    site_release: Any = None
    landing: Any = None
    joint_release: Any = None
    t_release: float | None = None
    release_state: Any = None
    k_loss = k_free
    first_loss = math.nan
    watch = RecatchWatch(gravity, h, free_flight=not in_air)
    z_prev: Any = None
    flight_start: Any = None  # (trajectory time, ball centre position, velocity) at the start of the free step
    q_rel = np.asarray(trajectory.q_release, dtype=float)
    qd_rel = np.asarray(trajectory.qdot_release, dtype=float)
    qd_rel2 = float(qd_rel @ qd_rel)

    def let_go(t):
        nonlocal ball_release, site_release, joint_release, t_release, z_prev
        data.eq_active[ball.weld_id] = 0
        ball_release = _ball_centre_state(ball, data.qpos[bq:bq + 7], data.qvel[bv:bv + 6])
        p, v = chain.release(data.qpos[qadr], data.qvel[vadr])
        site_release = (p[0], v[0])
        joint_release = (data.qpos[qadr].copy(), data.qvel[vadr].copy(), data.qpos[bq:bq + 7].copy(),
                         data.qvel[bv:bv + 6].copy())
        z_prev = ball_release[0][2]
        t_release = t

    def step(dt):
        if dt == h:
            mujoco.mj_step(model, data)
            return
        model.opt.timestep = dt
        try:
            mujoco.mj_step(model, data)
        finally:
            model.opt.timestep = h

    def control(k, held):
        if servo is not None:
            return servo(times[k], data.qpos[qadr], data.qvel[vadr], held)
        tau, mass = inv(q_ff[k], qd_ff[k], qdd_ff[k], held=held)
        tau += mass @ (kp * (q_ref[k] - qpos_log[k, qadr]) + kd * (qd_ref[k] - qvel_log[k, vadr]))
        ctrl = tau / motors.gain
        if motors.ctrl_limited:
            ctrl = np.clip(ctrl, motors.ctrl_lo, motors.ctrl_hi)
        return ctrl, motors.applied(ctrl) if motors.force_limited else ctrl * motors.gain

    k = 0
    with _captured_warnings() as warning_texts:
        while True:
            qpos_log[k] = data.qpos
            qvel_log[k] = data.qvel
            if mechanism is not None:
                if k == k_free:  # at the step's start, or within the step at release_time
                    mechanism.command(data, float(times[k]) if release_time is None else float(release_time))
                if t_release is None and mechanism.command_time is not None and mechanism.contact_lost(model, data):
                    release_state = mechanism.state_at_loss(model, data, float(times[k]))
                    let_go(times[k])
                    k_loss = k
                    first_loss = float(times[k])
                elif t_release is not None and watch.watching:
                    lost = mechanism.contact_lost(model, data)  # (with the kinematics of this state)
                    gap = float(np.linalg.norm(data.xpos[ball.body_id] - data.site_xpos[chain.site_id]))
                    if watch.update(lost, qvel_log[k, bv:bv + 3], qvel_log[k - 1, bv:bv + 3], gap, times[k]):
                        release_state = mechanism.state_at_loss(model, data, float(times[k]))
                        let_go(times[k])
                        k_loss = k
                if t_release is not None:
                    flight_start = (times[k],) + _ball_centre_state(ball, qpos_log[k, bq:bq + 7],
                                                                    qvel_log[k, bv:bv + 6])
                ctrl, applied = control(k, t_release is None)
                ctrl_log[k, act_ids] = ctrl
                torque_log[k] = applied
                if (landing is not None and k >= k_end_traj) or k == k_max:
                    break
                data.ctrl[act_ids] = ctrl
                mechanism.advance(model, data, float(times[k]))  # its control, and the step
            else:
                if release_on_state and t_release is None and qd_rel2 > 0:
                    s_now = float(qd_rel @ (data.qpos[qadr] - q_rel)) / qd_rel2  # [s] to the release state
                    ds = float(qd_rel @ data.qvel[vadr]) / qd_rel2
                    if s_now >= 0.0:
                        k_free, split = k, 0.0
                    elif ds > 0 and s_now + ds * h > 0.0:
                        k_free, split = k, -s_now / ds
                if k == k_free and split == 0.0:
                    let_go(times[k])
                if k > k_free or (k == k_free and split == 0.0):
                    flight_start = (times[k],) + _ball_centre_state(ball, qpos_log[k, bq:bq + 7],
                                                                    qvel_log[k, bv:bv + 6])
                ctrl, applied = control(k, k < k_free or (k == k_free and split > 0.0))
                ctrl_log[k, act_ids] = ctrl
                torque_log[k] = applied
                if (landing is not None and k >= k_end_traj) or k == k_max:
                    break
                data.ctrl[act_ids] = ctrl
                if k == k_free and split > 0.0:
                    step(split)
                    if data.warning.number.any():
                        _raise_warning(data, times[k] + split, warning_texts)
                    let_go(times[k] + split)
                    flight_start = (times[k] + split,) + ball_release
                    data.ctrl[act_ids] = control(k, False)[0]  # the rest of the step without the ball
                    step(h - split)
                else:
                    step(h)
            if data.warning.number.any():  # mj_step's own checks flag a non-finite state as a warning
                _raise_warning(data, times[k + 1], warning_texts)
            if data.ncon:
                contacts.record(data, times[k + 1])
            if landing is None and t_release is not None:
                z_new = _ball_centre_z(ball, data.qpos)
                if z_prev > 0.0 >= z_new:  # the downward crossing (a release below z = 0 first rises through it)
                    t0, p0, v0 = flight_start
                    if in_air:  # not a parabola: the Hermite path between the step ends
                        p1, v1 = _ball_centre_state(ball, data.qpos[bq:bq + 7], data.qvel[bv:bv + 6])
                        tc, xy = hermite_crossing(p0, v0, p1, v1, times[k] + h - t0)
                        landing = (k, t0 + tc, xy)
                    else:
                        tc = _crossing(p0[2], v0[2], float(gravity[2]), times[k] + h - t0)
                        landing = (k, t0 + tc, p0[:2] + v0[:2] * tc + 0.5 * gravity[:2] * tc * tc)
                z_prev = z_new
            k += 1
    if t_release is None:
        raise SimulationError("the arm never reached the release state" if release_on_state else
                              "the ball never left the gripper" if mechanism is not None and k_free < k_max else
                              "the release falls after the end of the rollout")
    if mechanism is not None:
        if watch.touching:
            raise SimulationError(f"the gripper caught the ball again at t = {watch.recontacts[-1]:.4f} s and still "
                                  "held it at the end of the rollout")
        k_free = k_loss
    last = k + 1
    _check_finite(qpos_log[:last], qvel_log[:last], ctrl_log[:last], times[:last])
    reason = None
    if landing is None:
        z, vz = float(ball_release[0][2]), float(ball_release[1][2])
        g = -float(gravity[2])
        if g > 0 and z + max(vz, 0.0) ** 2 / (2.0 * g) < 0.0:
            reason = (f"the ball was released at z = {z:+.3f} m, below the landing plane z = 0, and never rises "
                      "to it")
        else:
            reason = f"the ball did not come down to the landing plane within {max_flight:g} s of the release"
        landing = (last - 1, math.nan, None)
    rollout = Rollout(
        model=model, timestep=h, times=times[:last], qpos=qpos_log[:last], qvel=qvel_log[:last],
        ctrl=ctrl_log[:last], joint_torque=torque_log[:last], q_ref=q_ref[:last], qd_ref=qd_ref[:last],
        release_index=k_free, release_time=float(t_release),
        ball_release_position=np.array(ball_release[0]), ball_release_velocity=np.array(ball_release[1]),
        site_release_position=np.array(site_release[0]), site_release_velocity=np.array(site_release[1]),
        landing_index=int(landing[0]), landing_time=float(landing[1]),
        landing_point=None if landing[2] is None else np.array(landing[2]),
        joint_names=arm.joint_names, qpos_adr=qadr.copy(), dof_adr=vadr.copy(), ball_qpos_adr=bq,
        ball_dof_adr=bv, release_joint_q=joint_release[0], release_joint_qd=joint_release[1],
        release_ball_qpos=joint_release[2], release_ball_qvel=joint_release[3],
        contacts=contacts.events() + ball_strikes(model, ball, qpos_log[:last], times[:last], k_free),
        release_state=release_state, first_contact_loss=None if mechanism is None else first_loss,
        recontacts=tuple(watch.recontacts))
    if reason is not None:
        raise NoLandingError(reason, rollout)
    return rollout


class NoLandingError(SimulationError):
    """The ball never came down to the landing plane; ``rollout`` is the simulation up to its end
    (``landing_point`` None), so that a validation can report it as a failed check."""

    def __init__(self, reason: str, rollout: Rollout):
        super().__init__(reason)
        self.rollout = rollout


CONTACT_EVENTS = 8
"""Distinct contacting body pairs a rollout records (the first time each pair touches)."""


class ContactLog:
    """The contacts of a rollout between the arm's bodies, and between the arm and the floor or any
    other geometry: the first time each pair of bodies touches (MuJoCo's own collision detection, a
    penetration ``dist <= 0``). The ball collides with nothing (its flight is checked separately)."""

    def __init__(self, model: mujoco.MjModel, ball: BallScene):
        self.model = model
        self.ball_geoms = set(ball.geom_ids)
        self.seen: dict = {}
        self.at_rest: set | None = None

    def record(self, data: mujoco.MjData, t: float) -> None:
        """Log the contacts in ``data`` at time t. The first call is the arm at rest in its start pose:
        the pairs of the arm's own bodies in contact there (fingers closed on each other, a link resting
        on its neighbour) are the model's own, not the throw's, and are left out of the log
        (:attr:`resting`); a contact with the floor or anything fixed to the world always counts."""
        first = self.at_rest is None
        if first:
            self.at_rest = set()
        for i in range(data.ncon):
            c = data.contact[i]
            if c.dist > 0.0 or c.geom1 in self.ball_geoms or c.geom2 in self.ball_geoms:
                continue
            b1 = int(self.model.geom_bodyid[c.geom1])
            b2 = int(self.model.geom_bodyid[c.geom2])
            key = (min(b1, b2), max(b1, b2))
            on_arm = self.model.body_weldid[b1] != 0 and self.model.body_weldid[b2] != 0
            if first and on_arm:  # the arm touching itself at rest; the floor or the world always counts
                self.at_rest.add(key)  # type: ignore[union-attr]
                continue
            if key in self.at_rest:  # type: ignore[operator]
                continue
            if key not in self.seen and len(self.seen) < CONTACT_EVENTS:
                self.seen[key] = (float(t), float(c.dist))

    @property
    def resting(self) -> tuple:
        """Names of the body pairs already in contact at rest in the start pose (not logged)."""
        name = self.model.body
        return tuple(sorted(f"{name(b1).name or 'world'} - {name(b2).name}" for b1, b2 in (self.at_rest or ())))

    def events(self) -> tuple:
        """((time [s], body 1, body 2, depth [m]), ...) in order of time."""
        name = self.model.body
        rows = [(t, name(b1).name or ("world" if b1 == 0 else f"#{b1}"), name(b2).name or f"#{b2}", -d)
                for (b1, b2), (t, d) in self.seen.items()]
        return tuple(sorted(rows))


BALL_STRIKE_WINDOW = 1.0
"""[s] After the release, how long the ball is checked against the arm (it is far away by then)."""


def ball_strikes(model: mujoco.MjModel, ball: BallScene, qpos: np.ndarray, times: np.ndarray,
                 release_index: int) -> tuple:
    """Where the arm strikes the released ball: the ball collides with nothing in the simulation (its
    flight is the landing's measure), so its distance to every collidable geom of the arm is measured
    with ``mj_geomDistance`` at each step for :data:`BALL_STRIKE_WINDOW` after the release. A geom that
    overlaps the ball at the release (the ball held inside the hand's geometry) counts only once the
    two have come apart. Returns ((time [s], arm body, 'ball', depth [m]), ...), the first strike per
    body."""
    arm_geoms = [g for g in range(model.ngeom) if g not in ball.geom_ids and model.geom_bodyid[g] != 0
                 and (model.geom_contype[g] or model.geom_conaffinity[g])]
    if not arm_geoms or not ball.geom_ids:
        return ()
    data = mujoco.MjData(model)
    b = ball.geom_ids[0]
    inside = set()
    events: dict = {}
    end = times[release_index] + BALL_STRIKE_WINDOW
    for k in range(release_index, len(times)):
        if times[k] > end:
            break
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        for g in arm_geoms:
            reach = model.geom_rbound[g] + model.geom_rbound[b]
            if reach > 0 and np.linalg.norm(data.geom_xpos[g] - data.geom_xpos[b]) > reach:
                inside.discard(g)
                continue
            d = mujoco.mj_geomDistance(model, data, g, b, 1.0, None)
            if k == release_index:
                if d <= 0.0:
                    inside.add(g)
            elif d > 0.0:
                inside.discard(g)
            elif g not in inside:
                body = model.body(int(model.geom_bodyid[g])).name or f"#{int(model.geom_bodyid[g])}"
                events.setdefault(body, (float(times[k]), body, model.body(ball.body_id).name or "ball", -float(d)))
    return tuple(sorted(events.values()))


def _check_grip_residual(data, ball: BallScene) -> None:
    rows = [(i) for i in range(data.nefc)
            if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and data.efc_id[i] == ball.weld_id]
    if rows and float(np.max(np.abs(data.efc_pos[rows]))) > _RESIDUAL_TOL:
        raise ModelError("the ball could not be placed in the grip without a weld residual "
                         f"({float(np.max(np.abs(data.efc_pos[rows]))):.2e}); check the weld's relpose")


@contextlib.contextmanager
def _captured_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts instead of printing them (stdout may carry JSON)."""
    texts: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(texts.append)
    try:
        yield texts
    finally:
        mujoco.set_mju_user_warning(previous)


def _raise_warning(data: mujoco.MjData, t: float, texts: list) -> None:
    warnings = data.warning.number
    names = [mujoco.mjtWarning(i).name.removeprefix("mjWARN_") for i in np.flatnonzero(warnings)]
    detail = f": {texts[0].split('. The simulation')[0]}" if texts else ""
    raise SimulationError(f"the simulation failed at t = {t:.4f} s (MuJoCo warning {', '.join(names)}{detail}); "
                          "a smaller timestep or softer gains may help")


def _check_finite(qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, times: np.ndarray) -> None:
    bad = ~(np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1) & np.isfinite(ctrl).all(axis=1))
    if bad.any():
        t = float(times[int(np.argmax(bad))])
        raise SimulationError(f"the simulated state or control became non-finite at t = {t:.4f} s")
