"""A throw in MuJoCo: the arm follows a planned trajectory through its motors, carrying the ball in
the weld ``grip``; the weld lets go at the release instant; the ball flies until its centre crosses
the landing plane z = 0 going down.

Scene
-----
The model simulated is the arm's throwing scene (:func:`simthrow.model.scene.build_scene`: the arm,
the free ball on its end-effector site, the weld ``grip`` whose solref follows the timestep
simulated, motors on the chain joints). A caller that runs several stages builds it once, after the
timestep and integrator are known, and passes it as ``scene=``; otherwise :func:`simulate` builds it.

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
and inertia lumped in, with the weld off so the ball's own free joint decouples. The weld itself is soft, so the ball really lags the site by a few micrometres; that
difference is left to the feedback (and shows as the ball-versus-site error at release).

Release
-------
Trajectory time and simulation time are aligned so that the release time t_R falls exactly on a step
boundary: the rollout starts ``K`` steps before t_R (at t_R - K h <= -settle, the arm at rest at the
start pose with the ball already in the grip), the weld is switched off (``data.eq_active``) at the
start of step K, and that whole step and every later one are free flight. The ball state recorded at
index K is the release state.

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
from dataclasses import dataclass, field

import mujoco
import numpy as np

from simthrow.model.arm import Arm
from simthrow.simulate.crossing import hermite_crossing
from simthrow.simulate.dynamics import InverseDynamics
from simthrow.errors import InputError, ModelError, SimthrowError, SimulationError
from simthrow.model.rotations import quat_to_mat
from simthrow.model.scene import INTEGRATORS, BallScene, ThrowScene, build_scene  # noqa: F401 (INTEGRATORS: re-exported)
from simthrow.trajectory.throw import ThrowTrajectory

_RESIDUAL_TOL = 1e-9  # [m, rad] weld residual allowed at the start (the ball is placed in the grip)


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

    Release: ``release_index``, ``release_time`` [s]; the ball centre's position [m] and velocity
    [m/s] there (``ball_release_*``), the site's (``site_release_*``, from the simulated joint state).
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
    landing_point: np.ndarray
    joint_names: tuple
    qpos_adr: np.ndarray = field(repr=False)
    dof_adr: np.ndarray = field(repr=False)
    ball_qpos_adr: int = field(repr=False)
    ball_dof_adr: int = field(repr=False)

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
        return self.q[self.release_index]

    @property
    def release_qd(self) -> np.ndarray:
        """Simulated joint speeds (n,) [rad/s] at the release."""
        return self.qd[self.release_index]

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


FEEDFORWARDS = ("midpoint", "start")
"""Where the feedforward is evaluated: "midpoint" (the default; reference state in the middle of the
step, step-average acceleration) or "start" (reference state and acceleration at the step start, the
naive zero-order hold; kept to measure the difference, see docs/validation.md)."""


def simulate(arm: Arm, trajectory: ThrowTrajectory, *, scene: ThrowScene | None = None,
             timestep: float | None = None, integrator: str | None = None, release_offset: int = 0,
             gains: Gains = Gains(), feedforward: str = "midpoint", settle: float = 0.05,
             max_flight: float = 10.0) -> Rollout:
    """Execute ``trajectory`` in the arm's throwing scene and throw the ball.

    scene: the scene to simulate (:func:`simthrow.model.scene.build_scene` of this arm, with the
    timestep and integrator of the run); when None it is built here with ``timestep`` [s] and
    ``integrator`` (None: the arm's own). Give either a scene or those two, not both.

    The arm rests at the start pose for at least ``settle`` [s] before the motion starts; the weld is
    switched off at the release step, or ``release_offset`` steps later (negative: earlier; for tests
    of the timing); the rollout ends at the first step boundary at which the ball has landed and the
    trajectory is over. ``max_flight`` [s]: how long after the release the ball may take to land.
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
    if scene is None:
        scene = build_scene(arm, timestep=timestep, integrator=integrator)
    elif timestep is not None or integrator is not None:
        raise InputError("give simulate() either a scene or a timestep/integrator to build one, not both")
    elif scene.arm is not arm and scene.chain.joint_names != arm.joint_names:
        raise InputError(f"the scene was built for arm {scene.arm.name!r}, not for {arm.name!r}")
    model = scene.model
    h = float(model.opt.timestep)
    motors = scene.motors
    ball = scene.ball
    chain = scene.chain
    qadr, vadr = chain.qpos_adr, chain.dof_adr
    bq, bv = ball.qpos_adr, ball.dof_adr
    t_r = float(trajectory.release_time)

    # Step k starts at trajectory time t_r + (k - k_release) h: the release is a step boundary.
    k_release = int(math.ceil((t_r + settle) / h - 1e-9))
    k_free = k_release + int(release_offset)
    if k_free < 0:
        raise SimthrowError(f"release offset {release_offset} puts the release before the rollout starts")
    k_end_traj = k_release + int(math.ceil((trajectory.duration - t_r) / h - 1e-9))
    k_max = max(k_end_traj, k_free + int(math.ceil(max_flight / h)))
    times = t_r + (np.arange(k_max + 1) - k_release) * h

    # Reference at the step starts (feedback) and the feedforward state of each step.
    q_ref, qd_ref, qdd_ref = trajectory.sample(times)
    if feedforward == "midpoint":
        q_ff, qd_ff, _ = trajectory.sample(times + 0.5 * h)
        qdd_ff = np.zeros_like(qd_ref)
        qdd_ff[:-1] = (qd_ref[1:] - qd_ref[:-1]) / h
    else:
        q_ff, qd_ff, qdd_ff = q_ref, qd_ref, qdd_ref
    inv = InverseDynamics(scene)

    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    data.qpos[qadr] = q_ref[0]
    data.qvel[:] = 0.0
    mujoco.mj_kinematics(model, data)
    pos, quat = ball.held_pose(data)
    data.qpos[bq:bq + 3] = pos
    data.qpos[bq + 3:bq + 7] = quat
    mujoco.mj_forward(model, data)
    _check_grip_residual(data, ball)

    rows = k_max + 1
    qpos_log = np.empty((rows, model.nq))
    qvel_log = np.empty((rows, model.nv))
    ctrl_log = np.zeros((rows, model.nu))
    torque_log = np.empty((rows, arm.n))
    kp, kd = gains.kp, gains.kd
    gravity = model.opt.gravity.copy()
    in_air = model.opt.density > 0 or model.opt.viscosity > 0  # MuJoCo's fluid forces act on the ball
    ball_release = site_release = landing = None
    z_prev = None
    k = 0
    with _captured_warnings() as warning_texts:
        while True:
            qpos_log[k] = data.qpos
            qvel_log[k] = data.qvel
            if k == k_free:
                data.eq_active[ball.weld_id] = 0
                ball_release = _ball_centre_state(ball, data.qpos[bq:bq + 7], data.qvel[bv:bv + 6])
                p, v = chain.release(data.qpos[qadr], data.qvel[vadr])
                site_release = (p[0], v[0])
                z_prev = ball_release[0][2]
            tau, mass = inv(q_ff[k], qd_ff[k], qdd_ff[k], held=k < k_free)
            tau += mass @ (kp * (q_ref[k] - data.qpos[qadr]) + kd * (qd_ref[k] - data.qvel[vadr]))
            ctrl = tau / motors.gain
            if motors.ctrl_limited:
                ctrl = np.clip(ctrl, motors.ctrl_lo, motors.ctrl_hi)
            ctrl_log[k, motors.ids] = ctrl
            torque_log[k] = motors.applied(ctrl) if motors.force_limited else ctrl * motors.gain
            if (landing is not None and k >= k_end_traj) or k == k_max:
                break
            data.ctrl[motors.ids] = ctrl
            mujoco.mj_step(model, data)
            if data.warning.number.any():  # mj_step's own checks flag a non-finite state as a warning
                _raise_warning(data, times[k + 1], warning_texts)
            if landing is None and k >= k_free:
                z_new = _ball_centre_z(ball, data.qpos)
                if z_prev > 0.0 >= z_new:  # the downward crossing (a release below z = 0 first rises through it)
                    p0, v0 = _ball_centre_state(ball, qpos_log[k, bq:bq + 7], qvel_log[k, bv:bv + 6])
                    if in_air:  # not a parabola: the Hermite path between the step ends
                        p1, v1 = _ball_centre_state(ball, data.qpos[bq:bq + 7], data.qvel[bv:bv + 6])
                        tc, xy = hermite_crossing(p0, v0, p1, v1, h)
                        landing = (k, times[k] + tc, xy)
                    else:
                        tc = _crossing(p0[2], v0[2], float(gravity[2]), h)
                        landing = (k, times[k] + tc, p0[:2] + v0[:2] * tc + 0.5 * gravity[:2] * tc * tc)
                z_prev = z_new
            k += 1
    if landing is None:
        raise SimulationError(f"the ball did not come down to the landing plane within {max_flight:g} s "
                              "of the release")
    last = k + 1
    _check_finite(qpos_log[:last], qvel_log[:last], ctrl_log[:last], times[:last])
    return Rollout(
        model=model, timestep=h, times=times[:last], qpos=qpos_log[:last], qvel=qvel_log[:last],
        ctrl=ctrl_log[:last], joint_torque=torque_log[:last], q_ref=q_ref[:last], qd_ref=qd_ref[:last],
        release_index=k_free, release_time=float(times[k_free]),
        ball_release_position=np.array(ball_release[0]), ball_release_velocity=np.array(ball_release[1]),
        site_release_position=np.array(site_release[0]), site_release_velocity=np.array(site_release[1]),
        landing_index=int(landing[0]), landing_time=float(landing[1]), landing_point=np.array(landing[2]),
        joint_names=arm.joint_names, qpos_adr=qadr.copy(), dof_adr=vadr.copy(), ball_qpos_adr=bq,
        ball_dof_adr=bv)


def _check_grip_residual(data, ball: BallScene) -> None:
    rows = [(i) for i in range(data.nefc)
            if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and data.efc_id[i] == ball.weld_id]
    if rows and float(np.max(np.abs(data.efc_pos[rows]))) > _RESIDUAL_TOL:
        raise ModelError("the ball could not be placed in the grip without a weld residual "
                         f"({float(np.max(np.abs(data.efc_pos[rows]))):.2e}); check the weld's relpose")


@contextlib.contextmanager
def _captured_warnings():
    """Collect MuJoCo's warning texts instead of printing them (stdout may carry JSON)."""
    texts: list = []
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
