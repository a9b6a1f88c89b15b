"""The gripper measured on a test rig: a 1 m link turning at a constant speed about a vertical axis,
with the fingers (or the weld) at its tip; the numbers of docs/gripper.md.

The rig
-------
A hinge about z at height ``height`` [m] carries a link of ``length`` [m] along its x axis with the
tool site at the tip. The hinge has an armature of 1e4 kg m^2 and no actuator, so started at speed
omega it keeps turning at omega (the ball's reaction on it changes the speed by less than 1e-5
rad/s over a release). The fingers close along the link's y axis (the tool's direction of motion),
their approach axis is the link (outward), so the plane of the finger faces is the vertical plane
through the link: the ball's weight and the centripetal load omega^2 R are both held by friction,
and the ball slides out radially and drops once the squeeze goes. A 57 g, 33 mm-radius ball (about a
tennis ball).

Every run starts with the link at angle 0 turning at omega and the ball in the grip moving with the
tool point; the open command goes out at ``command_time``; the loop steps MuJoCo, asks the
mechanism each step (:mod:`simthrow.simulate.grasp`), records the ball's state at the contact loss,
and steps on until the ball's centre crosses z = 0, where the landing is the parabola through the
step-start state (MuJoCo's RK4 integrates free flight exactly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.flight.vacuum import VACUUM
from simthrow.model.gripper import GripperSpec, add_fingers
from simthrow.model.kinematics import SerialChain
from simthrow.simulate.grasp import (
    FingerRelease,
    FingerReleasePrediction,
    ReleaseState,
    WeldRelease,
    grasp_check,
    hand_motion,
    predict_finger_release,
)

BALL_MASS = 0.057
"""[kg] The rig's ball (about a tennis ball)."""
BALL_RADIUS = 0.033
"""[m] The rig's ball."""
RIG_FRAME = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""The gripper frame in the link's frame: finger axis = link y, across = z (up), approach = link x."""

RIG_HOLD_FROM = 0.05
"""[s] When the weld lets go on the rig and the pads take the ball's load."""


@dataclass(frozen=True)
class Spin:
    """A joint turning at a constant speed omega [rad/s] from angle 0: ``sample(t)`` like a plan's."""

    omega: float

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return (self.omega * t)[:, None], np.full((t.size, 1), self.omega), np.zeros((t.size, 1))


def rig_spec(timestep: float = 1e-3, length: float = 1.0, height: float = 1.0, weld: bool = False) -> mujoco.MjSpec:
    """The rig without its gripper: the link, the tool site, the free ball on the site (and, with
    ``weld``, a weld ``grip`` holding it)."""
    spec = mujoco.MjSpec()
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    link = spec.worldbody.add_body(name="link", pos=[0.0, 0.0, height])
    hinge = link.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0])
    hinge.armature = 1e4
    link.add_geom(name="link", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0.0, 0.0, 0.0, length - 0.06, 0.0, 0.0],
                  size=[0.02, 0.0, 0.0], contype=0, conaffinity=0, mass=1.0)
    link.add_site(name="tool", pos=[length, 0.0, 0.0])
    ball = spec.worldbody.add_body(name="ball", pos=[length, 0.0, height])
    ball.add_freejoint(name="ball_joint")
    ball.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_RADIUS, 0.0, 0.0], mass=BALL_MASS,
                  contype=0, conaffinity=0)
    if weld:
        grip = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1="link",
                                 name2="ball", name="grip")
        grip.data[:] = 0.0
        grip.data[10] = 1.0
        grip.solref[:] = [max(0.004, 4 * timestep), 1.0]
        grip.solimp[:] = [0.9999, 0.9999, 0.001, 0.5, 2.0]
    return spec


@dataclass(frozen=True)
class RigRun:
    """One run of the rig: the measured release, the landing MuJoCo's ball makes, the vacuum landing
    of the measured release state, the largest departure of the ball's velocity from free flight
    after the loss [m/s] (a touch of a pad shows here, even one inside a step), and the prediction
    from the plan (fingers only). The slip before the command is ``release.slip``."""

    release: ReleaseState
    landing: np.ndarray
    landing_from_state: np.ndarray
    kick_after_loss: float
    prediction: FingerReleasePrediction | None
    omega: float


def run_rig(gripper: GripperSpec | None, omega: float, command_time: float, *, timestep: float = 1e-3,
            height: float = 1.0, max_time: float = 5.0) -> RigRun:
    """Run the rig with ``gripper``'s fingers (None: the weld) turning at ``omega`` [rad/s]; the open
    command at ``command_time`` [s]."""
    spec = rig_spec(timestep, height=height, weld=True)
    names = None
    if gripper is not None:
        names = add_fingers(spec, "link", [1.0, 0.0, 0.0], RIG_FRAME, BALL_RADIUS, gripper)
    model = spec.compile()
    data = mujoco.MjData(model)
    chain = SerialChain(model, "tool")
    mech: FingerRelease | WeldRelease
    if names is not None and gripper is not None:
        mech = FingerRelease(model, names, gripper, hold_from=RIG_HOLD_FROM)
    else:
        mech = WeldRelease(model, hold_from=RIG_HOLD_FROM)
    ball = mech.ball
    qb, vb = mech.qadr, mech.vadr
    data.qvel[chain.dof_adr[0]] = omega
    data.qpos[qb:qb + 3] = [1.0, 0.0, height]
    data.qvel[vb:vb + 3] = [0.0, omega, 0.0]
    data.qvel[vb + 3:vb + 6] = [0.0, 0.0, omega]
    mujoco.mj_forward(model, data)
    mech.prepare(model, data)
    h = timestep
    release = None
    landing = None
    kick = 0.0
    t_loss, v_loss = 0.0, np.zeros(3)
    k = 0
    k_cmd = int(round(command_time / h))
    z_prev = None
    start = None
    while k * h < max_time:
        t = k * h
        if k == k_cmd:
            mech.command(data, t)
        if release is None and mech.command_time is not None and mech.contact_lost(model, data):
            release = mech.state_at_loss(model, data, t)
            t_loss, v_loss = t, data.qvel[vb:vb + 3].copy()
            z_prev = float(data.xpos[ball][2])
        elif release is not None:
            # free flight: the velocity must be v_loss + g (t - t_loss) exactly; a touch kicks it
            free = v_loss + model.opt.gravity * (t - t_loss)
            kick = max(kick, float(np.linalg.norm(data.qvel[vb:vb + 3] - free)))
            z = float(data.xpos[ball][2])
            if z_prev is not None and z_prev > 0.0 >= z and start is not None:
                p0, v0 = start
                gz = float(model.opt.gravity[2])
                tau = (-v0[2] - math.sqrt(v0[2] ** 2 - 2.0 * gz * p0[2])) / gz
                landing = p0[:2] + v0[:2] * tau
                break
            z_prev = z
        if release is not None:
            start = (data.qpos[qb:qb + 3].copy(), data.qvel[vb:vb + 3].copy())
        mech.advance(model, data, t)
        if data.warning.number.any():
            raise RuntimeError(f"MuJoCo warning at t = {t:.4f} s")
        k += 1
    if release is None or landing is None:
        raise RuntimeError("the ball was not released or did not land")
    land = VACUUM.landing(release.ball_position, release.ball_velocity)
    prediction = None
    if gripper is not None:
        prediction = predict_finger_release(model, chain, Spin(omega), gripper, RIG_FRAME, BALL_MASS, command_time,
                                            hold_from=RIG_HOLD_FROM)
    return RigRun(release=release, landing=np.asarray(landing), landing_from_state=np.asarray(land.point),
                  kick_after_loss=kick, prediction=prediction, omega=omega)


def hold_slip(gripper: GripperSpec, omega: float, duration: float = 1.0, timestep: float = 1e-3) -> tuple:
    """Hold the ball on the rig turning at ``omega`` [rad/s] for ``duration`` [s] (no command):
    the ball's largest displacement relative to the hand after the weld lets go at 0.05 s [m], and
    the grasp check (:class:`simthrow.simulate.grasp.GraspCheck`)."""
    spec = rig_spec(timestep, weld=True)
    names = add_fingers(spec, "link", [1.0, 0.0, 0.0], RIG_FRAME, BALL_RADIUS, gripper)
    model = spec.compile()
    data = mujoco.MjData(model)
    chain = SerialChain(model, "tool")
    mech = FingerRelease(model, names, gripper, hold_from=RIG_HOLD_FROM)
    qb, vb = mech.qadr, mech.vadr
    data.qvel[chain.dof_adr[0]] = omega
    data.qpos[qb:qb + 3] = [1.0, 0.0, 1.0]
    data.qvel[vb:vb + 3] = [0.0, omega, 0.0]
    data.qvel[vb + 3:vb + 6] = [0.0, 0.0, omega]
    mujoco.mj_forward(model, data)
    mech.prepare(model, data)
    for k in range(int(round(duration / timestep))):
        mech.advance(model, data, k * timestep)
        if mech.slip > 0.05:  # gone
            break
    mech.control(data, duration)
    motion = hand_motion(model, chain, Spin(omega), np.linspace(0.0, duration, 11), RIG_FRAME)
    check = grasp_check(motion, gripper, BALL_MASS, model.opt.gravity)
    return mech.slip, check


@dataclass(frozen=True)
class GridRow:
    """One case of :func:`prediction_grid`: inputs, measured and predicted release, their differences."""

    omega: float
    open_speed: float
    friction: float
    run: RigRun

    @property
    def loss_time_error(self) -> float:
        """[s] MuJoCo's estimated loss instant minus the predicted one."""
        assert self.run.prediction is not None
        return self.run.release.contact_loss_estimate - self.run.prediction.contact_loss_time

    @property
    def landing_error(self) -> float:
        """[m] Distance between the predicted landing and MuJoCo's."""
        assert self.run.prediction is not None
        return float(np.linalg.norm(self.run.prediction.landing - self.run.landing))


def prediction_grid(omegas=(2.0, 2.5, 3.0), open_speeds=(0.05, 0.1, 0.15), frictions=(0.5, 1.0), *,
                    grip_force: float = 20.0, command_time: float = 0.2) -> list:
    """The prediction against MuJoCo on the rig over a grid of arm speeds [rad/s], opening speeds
    [m/s] and frictions, with a Robotiq 2F-85 at ``grip_force`` [N]."""
    from simthrow.model.gripper import gripper as catalogue

    rows = []
    for omega in omegas:
        for speed in open_speeds:
            for mu in frictions:
                g = catalogue("robotiq-2f85", grip_force=grip_force, open_speed=speed, friction=mu)
                rows.append(GridRow(omega, speed, mu, run_rig(g, omega, command_time)))
    return rows


def grid_table(rows) -> str:
    """The grid as a markdown table (times in ms, speeds in mm/s, distances in mm)."""
    out = ["| omega [rad/s] | open [m/s] | mu | loss after command, MuJoCo / predicted [ms] | "
           "speed difference, MuJoCo / predicted [mm/s] | slip before command, MuJoCo / predicted [mm] | "
           "clears (pred.) | "
           "landing error of the prediction [mm] | free-flight check [mm] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        run, p = r.run, r.run.prediction
        out.append(
            f"| {r.omega:g} | {r.open_speed:g} | {r.friction:g} | "
            f"{(run.release.contact_loss_estimate - run.release.command_time) * 1e3:.2f} / "
            f"{(p.contact_loss_time - p.command_time) * 1e3:.2f} | "
            f"{np.linalg.norm(run.release.velocity_difference_at_estimate) * 1e3:.1f} / "
            f"{np.linalg.norm(p.velocity_difference) * 1e3:.1f} | "
            f"{run.release.slip * 1e3:.2f} / {p.hold_slip * 1e3:.2f} | "
            f"{'yes' if p.clears else 'no'} | {r.landing_error * 1e3:.2f} | "
            f"{np.linalg.norm(run.landing_from_state - run.landing) * 1e3:.4f} |")
    return "\n".join(out)


def slip_onset(omega: float, friction: float, factors=(0.8, 0.95, 1.05, 1.25), duration: float = 0.5) -> list:
    """For grip forces at ``factors`` times the grasp check's needed squeeze, whether MuJoCo's ball
    is lost (more than 10 mm of slip in ``duration`` s, far beyond the creep of a held ball):
    a list of (factor, grip force [N], slip [m], check holds)."""
    from simthrow.model.gripper import gripper as catalogue

    probe = catalogue("robotiq-2f85", friction=friction)
    _, check = hold_slip(probe, omega, duration=0.01)
    out = []
    for f in factors:
        g = catalogue("robotiq-2f85", grip_force=f * check.needed_force, friction=friction)
        slip, c = hold_slip(g, omega, duration=duration)
        out.append((f, g.grip_force, slip, c.holds))
    return out
