"""The fingers on the shipped arms: their throwing scene with the fingers added, a planned throw
stepped by a small computed-torque loop of this module's own, and the release by the weld and by the
fingers compared in the same loop (the numbers of docs/gripper.md).

The scene is :func:`simthrow.model.scene.build_scene` of the arm plus
:func:`simthrow.model.gripper.add_fingers` at the tool, on a copy of the scene's MjSpec. The
fingers' frame: the approach axis is the lever from the last chain joint whose lever to the tool
point is not along its own axis (the link the tool sits on), the finger axis is that joint's axis
(so the finger faces contain the directions that joint moves the tool in: on a planar arm, the
throwing plane).

The loop is the rollout's control law (computed torque with the midpoint feedforward of
:mod:`simthrow.simulate.rollout`, gains 60 rad/s and damping ratio 1): the feedforward is
:class:`simthrow.simulate.dynamics.InverseDynamics` of this scene, with the ball held until it
leaves (the fingers' own mass rides on the hand as rigid bodies). The open command falls on a step
boundary. The weld releases at the planned instant: :func:`loop` with the weld reproduces
:func:`simthrow.simulate.rollout.simulate`'s landing (checked in the tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.flight.vacuum import VACUUM
from simthrow.model.arm import Arm
from simthrow.model.gripper import FingerNames, GripperSpec, add_fingers
from simthrow.model.kinematics import SerialChain
from simthrow.model.motors import chain_motors
from simthrow.model.scene import BallScene, ThrowScene, build_scene
from simthrow.simulate.dynamics import InverseDynamics
from simthrow.simulate.grasp import FingerRelease, ReleaseState, WeldRelease, predict_finger_release
from simthrow.simulate.rollout import RecatchWatch

GAINS = (60.0, 1.0)
"""Feedback natural frequency [rad/s] and damping ratio (the rollout's defaults)."""


@dataclass(frozen=True)
class FingerScene:
    """An arm's throwing scene with the fingers: the scene, what was added, the gripper frame in the
    holder's frame, the gripper."""

    scene: ThrowScene
    names: FingerNames
    frame: np.ndarray
    gripper: GripperSpec


def finger_frame(model: mujoco.MjModel, chain: SerialChain) -> np.ndarray:
    """The gripper frame (3, 3) in the tool's body frame at qpos0 (module docstring)."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    holder = int(model.site_bodyid[chain.site_id])
    rot = data.xmat[holder].reshape(3, 3)
    site = data.site_xpos[chain.site_id]
    for j in reversed(chain.joint_ids):
        axis = data.xaxis[j] / np.linalg.norm(data.xaxis[j])
        lever = site - data.xanchor[j]
        lever = lever - (lever @ axis) * axis
        if np.linalg.norm(lever) > 0.01:
            z = lever / np.linalg.norm(lever)
            x = axis
            y = np.cross(z, x)
            return rot.T @ np.column_stack([x, y, z])
    raise ValueError("no chain joint moves the tool point")


def finger_scene(arm: Arm, gripper: GripperSpec, timestep: float | None = None, trajectory=None,
                 frame=None) -> FingerScene:
    """The arm's throwing scene with ``gripper``'s fingers holding the ball (module docstring), in
    ``frame`` (3, 3) in the holder's frame when given; otherwise, with a ``trajectory``, the gripper
    frame is chosen from its release (:func:`simthrow.simulate.grasp.finger_frame_from_plan`), and
    without one from the geometry (:func:`finger_frame`)."""
    from simthrow.simulate.grasp import finger_frame_from_plan

    base = build_scene(arm, timestep=timestep)
    assert base.spec is not None
    spec = base.spec.copy()
    holder = base.model.body(base.ball.holder_id).name
    if frame is not None:
        frame = np.asarray(frame, dtype=float)
    elif trajectory is None:
        frame = finger_frame(base.model, base.chain)
    else:
        frame = finger_frame_from_plan(base.model, base.chain, trajectory, gripper)
    radius = float(base.model.geom_size[base.ball.geom_ids[0], 0])
    names = add_fingers(spec, holder, base.ball.centre_in_holder(), frame, radius, gripper,
                        ball_geom=base.model.geom(base.ball.geom_ids[0]).name)
    model = spec.compile()
    chain = SerialChain(model, base.chain.site)
    b = base.ball
    body = model.body(base.model.body(b.body_id).name).id
    jnt = int(model.body_jntadr[body])
    ball = BallScene(body_id=body, joint_id=jnt, qpos_adr=int(model.jnt_qposadr[jnt]),
                     dof_adr=int(model.jnt_dofadr[jnt]),
                     geom_ids=tuple(model.geom(base.model.geom(g).name).id for g in b.geom_ids),
                     weld_id=b.weld_id, holder_id=model.body(holder).id, mass=b.mass, inertia=b.inertia.copy(),
                     inertia_quat=b.inertia_quat.copy(), com=b.com.copy(), rel_pos=b.rel_pos.copy(),
                     rel_quat=b.rel_quat.copy())
    scene = ThrowScene(arm=arm, model=model, spec=spec, chain=chain, ball=ball, motors=chain_motors(model, chain))
    return FingerScene(scene=scene, names=names, frame=frame, gripper=gripper)


def weld_scene(arm: Arm, timestep: float | None = None) -> ThrowScene:
    """The arm's throwing scene with the weld (as the validation simulates it)."""
    return build_scene(arm, timestep=timestep)


@dataclass(frozen=True)
class ArmRun:
    """One throw of :func:`loop`: the release state (the last contact loss), the landing (2,) [m] of
    MuJoCo's ball, the vacuum landing (2,) of the release state, the first contact loss [s] and the
    instants [s] the gripper touched the ball again after it."""

    release: ReleaseState
    landing: np.ndarray
    landing_from_state: np.ndarray
    first_contact_loss: float = float("nan")
    recontacts: tuple = ()


def loop(scene: ThrowScene, trajectory, mechanism, command_time: float, *, settle: float = 0.05,
         max_flight: float = 10.0) -> ArmRun:
    """Step ``trajectory`` in ``scene`` with the rollout's control law; the mechanism
    (:mod:`simthrow.simulate.grasp`) gets its open command at ``command_time`` [s], at the start of
    the step that holds it (the fingers' ramp starts at the instant itself; the weld is released at
    that step's start, so give it a step boundary); the ball flies until its centre crosses z = 0.
    After the first contact loss the loop watches for the gripper catching the ball again with the
    rollout's :class:`simthrow.simulate.rollout.RecatchWatch`; the release that flies is then the
    last loss. The feedforward stops carrying the ball at the first."""
    model = scene.model
    chain = scene.chain
    motors = scene.motors if scene.motors is not None else chain_motors(model, chain)
    inv = InverseDynamics(scene)
    h = float(model.opt.timestep)
    t_r = float(trajectory.release_time)
    k_r = int(math.ceil((t_r + settle) / h - 1e-9))
    k_cmd = k_r + int(math.floor((command_time - t_r) / h + 1e-9))  # the step that holds the command
    k_max = int(math.ceil((trajectory.duration - t_r) / h)) + k_r + int(max_flight / h)
    times = t_r + (np.arange(k_max + 1) - k_r) * h
    q_ref, qd_ref, _ = trajectory.sample(times)
    q_ff, qd_ff, _ = trajectory.sample(times + 0.5 * h)
    qdd_ff = np.zeros_like(qd_ref)
    qdd_ff[:-1] = (qd_ref[1:] - qd_ref[:-1]) / h
    kp, kd = GAINS[0] ** 2, 2.0 * GAINS[1] * GAINS[0]
    qa, va = chain.qpos_adr, chain.dof_adr
    ball = scene.ball
    bq, bv = ball.qpos_adr, ball.dof_adr
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    data.qpos[qa] = q_ref[0]
    mujoco.mj_kinematics(model, data)
    pos, quat = ball.held_pose(data)
    data.qpos[bq:bq + 3] = pos
    data.qpos[bq + 3:bq + 7] = quat
    mujoco.mj_forward(model, data)
    mechanism.prepare(model, data)
    release = None
    landing = None
    start = None
    z_prev = None
    first_loss = float("nan")
    watch = RecatchWatch(model.opt.gravity, h)
    v_prev = data.qvel[bv:bv + 3].copy()
    for k in range(k_max):
        t = float(times[k])
        if k == k_cmd:
            mechanism.command(data, command_time)  # the fingers' ramp starts at that instant
        if release is None and mechanism.command_time is not None and mechanism.contact_lost(model, data):
            release = mechanism.state_at_loss(model, data, t)
            first_loss = t
            z_prev = float(release.ball_position[2])
        elif release is not None:
            if watch.watching:
                lost = mechanism.contact_lost(model, data)
                gap = float(np.linalg.norm(data.xpos[ball.body_id] - data.site_xpos[chain.site_id]))
                if watch.update(lost, data.qvel[bv:bv + 3], v_prev, gap, t):
                    release = mechanism.state_at_loss(model, data, t)
            z = float(data.xpos[ball.body_id][2])
            if z_prev is not None and z_prev > 0.0 >= z and start is not None:
                p0, v0 = start
                gz = float(model.opt.gravity[2])
                tau = (-v0[2] - math.sqrt(v0[2] ** 2 - 2.0 * gz * p0[2])) / gz
                landing = p0[:2] + v0[:2] * tau
            z_prev = z
        if landing is not None and t >= trajectory.duration:
            break
        tau_ff, mass = inv(q_ff[k], qd_ff[k], qdd_ff[k], held=release is None)
        tau_ff = tau_ff + mass @ (kp * (q_ref[k] - data.qpos[qa]) + kd * (qd_ref[k] - data.qvel[va]))
        data.ctrl[motors.ids] = tau_ff / motors.gain
        if release is not None:
            start = (data.xpos[ball.body_id].copy(), data.qvel[bv:bv + 3].copy())
        v_prev = data.qvel[bv:bv + 3].copy()
        mechanism.advance(model, data, t)
        if data.warning.number.any():
            raise RuntimeError(f"MuJoCo warning at t = {t:.4f} s")
    if release is None or landing is None:
        raise RuntimeError("the ball was not released or did not land")
    land = VACUUM.landing(release.ball_position, release.ball_velocity)
    return ArmRun(release=release, landing=np.asarray(landing), landing_from_state=np.asarray(land.point),
                  first_contact_loss=first_loss, recontacts=tuple(watch.recontacts))


def weld_mechanism(scene: ThrowScene) -> WeldRelease:
    return WeldRelease(scene.model, site=scene.chain.site, ball_body=scene.model.body(scene.ball.body_id).name)


def finger_mechanism(fs: FingerScene, hold_from: float = 0.0) -> FingerRelease:
    s = fs.scene
    return FingerRelease(s.model, fs.names, fs.gripper, site=s.chain.site,
                         ball_body=s.model.body(s.ball.body_id).name, hold_from=hold_from)


@dataclass(frozen=True)
class ArmStudy:
    """The weld and the fingers on one arm (module docstring): every value a row of docs/gripper.md.

    planned (2,): the plan's landing; weld, fingers (:class:`ArmRun`): released at the planned
    instant (the fingers commanded then); predicted: the prediction of the uncompensated finger
    release; compensated: the fingers commanded early by the predicted delay (the command time
    whose predicted contact loss is the planned release); compensated_prediction; bench_delay [s]:
    the command-to-loss delay of the same gripper measured on the rig at rest; calibrated: the fingers
    commanded early by that measured delay; needed_force [N]: the grasp check's peak squeeze.
    """

    arm: str
    planned: np.ndarray
    weld: ArmRun
    fingers: ArmRun
    predicted: object
    compensated: ArmRun
    compensated_prediction: object
    bench_delay: float
    calibrated: ArmRun
    needed_force: float


def bench_delay(gripper: GripperSpec) -> float:
    """[s] Command to contact loss of ``gripper`` on the rig at rest (MuJoCo's estimate)."""
    from simthrow.experiments.gripper import run_rig

    run = run_rig(gripper, 0.0, 0.1)
    return run.release.contact_loss_estimate - run.release.command_time


def arm_study(arm: Arm, gripper: GripperSpec, trajectory, planned_landing) -> ArmStudy:
    """Run the comparison of :class:`ArmStudy` for a planned ``trajectory``."""
    from simthrow.simulate.grasp import grasp_check, hand_motion

    t_r = float(trajectory.release_time)
    ws = weld_scene(arm)
    weld = loop(ws, trajectory, weld_mechanism(ws), t_r)
    fs = finger_scene(arm, gripper, trajectory=trajectory)
    s = fs.scene
    motion = hand_motion(s.model, s.chain, trajectory, np.linspace(0.0, t_r, 400), fs.frame)
    check = grasp_check(motion, gripper, s.ball.mass, s.model.opt.gravity)

    def predict(t_cmd):
        return predict_finger_release(s.model, s.chain, trajectory, gripper, fs.frame, s.ball.mass, t_cmd)

    fingers = loop(s, trajectory, finger_mechanism(fs), t_r)
    predicted = predict(t_r)
    h = float(s.model.opt.timestep)
    delay = predicted.contact_loss_time - t_r
    t_cmd = t_r - h * round(delay / h)  # on a step boundary, as the loop commands
    comp_pred = predict(t_cmd)
    compensated = loop(s, trajectory, finger_mechanism(fs), t_cmd)
    bench = bench_delay(gripper)
    calibrated = loop(s, trajectory, finger_mechanism(fs), t_r - h * round(bench / h))
    return ArmStudy(arm=arm.name, planned=np.asarray(planned_landing, dtype=float), weld=weld, fingers=fingers,
                    predicted=predicted, compensated=compensated, compensated_prediction=comp_pred,
                    bench_delay=bench, calibrated=calibrated, needed_force=check.needed_force)


def compensated_command(predict, target, t_early: float, window: float = 0.01) -> float:
    """[s] The command time within ``window`` [s] of ``t_early`` whose predicted finger release
    (``predict(t) -> FingerReleasePrediction``) lands nearest ``target`` (2,) [m]: a bounded scalar
    minimisation of the predicted miss."""
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda t: float(np.linalg.norm(predict(t).landing - target)),
                          bounds=(t_early - window, t_early + window), method="bounded",
                          options={"xatol": 1e-6})
    return float(res.x)


def arm_rows(arms=("rr", "rrr", "6r"), gripper: GripperSpec | None = None, timesteps=(1e-3, 2.5e-4)) -> list:
    """For each arm and timestep: the weld, the uncompensated and the compensated finger release (the
    command early by the predicted delay, on a step boundary) with their predictions, as dicts of
    numbers in mm, ms, mm/s and rad/s (docs/gripper.md)."""
    from simthrow.model.gripper import gripper as catalogue
    from simthrow.pipeline.throw import plan
    from simthrow.simulate.grasp import grasp_check, hand_motion

    g = gripper if gripper is not None else catalogue("robotiq-2f85", grip_force=20.0)
    rows = []
    for name in arms:
        arm = Arm.builtin(name)
        planned = plan(arm)
        traj = planned.trajectory
        t_r = float(traj.release_time)
        target = np.asarray(planned.solution.landing, dtype=float)
        for h in timesteps:
            ws = weld_scene(arm, timestep=h)
            weld = loop(ws, traj, weld_mechanism(ws), t_r)
            fs = finger_scene(arm, g, timestep=h, trajectory=traj)
            s = fs.scene
            motion = hand_motion(s.model, s.chain, traj, np.linspace(0.0, t_r, 400), fs.frame)
            check = grasp_check(motion, g, s.ball.mass, s.model.opt.gravity)

            def predict(t_cmd, s=s, fs=fs, traj=traj):
                return predict_finger_release(s.model, s.chain, traj, g, fs.frame, s.ball.mass, t_cmd)

            raw, pred = _finger_throw(fs, traj, t_r)
            delay = pred.contact_loss_time - t_r
            t_early = t_r - delay
            early = loop(s, traj, finger_mechanism(fs), t_early)
            t_cmd = compensated_command(predict, target, t_early)
            comp_pred = predict(t_cmd)
            comp = loop(s, traj, finger_mechanism(fs), t_cmd)

            def mm(x):
                return float(np.linalg.norm(x)) * 1e3

            rows.append({
                "arm": name, "timestep_ms": h * 1e3, "needed_squeeze_N": check.needed_force,
                "weld_miss_mm": mm(weld.landing - target), **_release_numbers(raw, pred, t_r),
                "shift_mm": mm(raw.landing - target),
                "spin": float(np.linalg.norm(raw.release.ball_angular_velocity)),
                "spin_weld": float(np.linalg.norm(weld.release.ball_angular_velocity)),
                "early_miss_mm": mm(early.landing - target), "command_shift_ms": (t_cmd - t_early) * 1e3,
                "comp_miss_mm": mm(comp.landing - target), "comp_pred_miss_mm": mm(comp_pred.landing - target),
                "comp_clears_pred": comp_pred.clears, "comp_dv_mm_s": mm(comp.release.velocity_difference_at_estimate),
                "comp_free_flight_mm": mm(comp.landing_from_state - comp.landing)})
    return rows


def prediction_rows(arms=("rr", "rrr", "6r"), open_speeds=(0.05, 0.1, 0.15), frictions=(0.5, 1.0), *,
                    grip_force: float = 20.0, timestep: float | None = None) -> list:
    """The uncompensated finger release against its prediction on the study arms' farthest throws,
    over opening speeds [m/s] and frictions, with a Robotiq 2F-85 at ``grip_force`` [N]: dicts of
    numbers in mm, ms and mm/s (docs/gripper.md)."""
    from simthrow.model.gripper import gripper as catalogue
    from simthrow.pipeline.throw import plan

    rows = []
    for name in arms:
        arm = Arm.builtin(name)
        traj = plan(arm).trajectory
        t_r = float(traj.release_time)
        for speed in open_speeds:
            for mu in frictions:
                g = catalogue("robotiq-2f85", grip_force=grip_force, open_speed=speed, friction=mu)
                raw, pred = _finger_throw(finger_scene(arm, g, timestep=timestep, trajectory=traj), traj, t_r)
                rows.append({"arm": name, "open_speed": speed, "friction": mu, **_release_numbers(raw, pred, t_r)})
    return rows


def _finger_throw(fs: FingerScene, trajectory, command_time: float) -> tuple:
    """(MuJoCo's throw in :func:`loop`, its predicted release) of ``trajectory`` in ``fs``, the fingers
    commanded at ``command_time`` [s]."""
    s = fs.scene
    return (loop(s, trajectory, finger_mechanism(fs), command_time),
            predict_finger_release(s.model, s.chain, trajectory, fs.gripper, fs.frame, s.ball.mass, command_time))


def _release_numbers(run: ArmRun, pred, t_r: float) -> dict:
    """One uncompensated finger throw against its prediction, in ms, mm and mm/s."""
    return {"delay_ms": (run.release.contact_loss_estimate - t_r) * 1e3,
            "delay_pred_ms": (pred.contact_loss_time - t_r) * 1e3,
            "slip_mm": run.release.slip * 1e3, "slip_pred_mm": pred.hold_slip * 1e3,
            "dv_mm_s": float(np.linalg.norm(run.release.velocity_difference_at_estimate)) * 1e3,
            "dv_pred_mm_s": float(np.linalg.norm(pred.velocity_difference)) * 1e3,
            "clears_pred": pred.clears,
            "free_flight_mm": float(np.linalg.norm(run.landing_from_state - run.landing)) * 1e3,
            "recontacts": len(run.recontacts),
            "pred_error_mm": float(np.linalg.norm(pred.landing - run.landing)) * 1e3}


def prediction_table(rows) -> str:
    """:func:`prediction_rows` as a markdown table."""
    out = ["| arm | open [m/s] | mu | loss after command, MuJoCo / pred. [ms] | slip, MuJoCo / pred. [mm] | "
           "speed diff., MuJoCo / pred. [mm/s] | clears (pred.) / caught again / free-flight check [mm] | "
           "prediction error [mm] |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['arm']} | {r['open_speed']:g} | {r['friction']:g} | "
            f"{r['delay_ms']:.2f} / {r['delay_pred_ms']:.2f} | "
            f"{r['slip_mm']:.2f} / {r['slip_pred_mm']:.2f} | {r['dv_mm_s']:.1f} / {r['dv_pred_mm_s']:.1f} | "
            f"{'yes' if r['clears_pred'] else 'no'} / {r['recontacts']} / {r['free_flight_mm']:.3f} | "
            f"{r['pred_error_mm']:.1f} |")
    return "\n".join(out)


STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
"""[s] The timesteps of :func:`step_rows`, halving from the validation's 1 ms; the last is the
reference (the fingers' contacts at a sixteenth of each, :data:`simthrow.model.gripper.RELEASE_SUBSTEPS`)."""


def step_rows(arms=("rr", "rrr", "6r"), steps=STEPS, gripper: GripperSpec | None = None) -> list:
    """How MuJoCo's uncompensated finger release depends on the timestep: for each arm and step, the
    contact loss, the landing's distance from the landing at the smallest step, the free-flight check
    and the prediction's error (dicts of numbers in ms and mm, docs/gripper.md)."""
    from simthrow.model.gripper import gripper as catalogue
    from simthrow.pipeline.throw import plan

    g = gripper if gripper is not None else catalogue("robotiq-2f85", grip_force=20.0)
    rows = []
    for name in arms:
        arm = Arm.builtin(name)
        traj = plan(arm).trajectory
        t_r = float(traj.release_time)
        runs = []
        for h in steps:
            runs.append((h, *_finger_throw(finger_scene(arm, g, timestep=h, trajectory=traj), traj, t_r)))
        ref = runs[-1][1].landing
        for h, run, pred in runs:
            rows.append({"arm": name, "timestep_ms": h * 1e3,
                         "from_finest_mm": float(np.linalg.norm(run.landing - ref)) * 1e3,
                         **_release_numbers(run, pred, t_r)})
    return rows


def step_table(rows) -> str:
    """:func:`step_rows` as a markdown table."""
    out = ["| arm | step [ms] | loss after command [ms] | caught again | landing from the smallest step's [mm] | "
           "free-flight check [mm] | prediction error [mm] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['arm']} | {r['timestep_ms']:g} | {r['delay_ms']:.2f} | {r['recontacts']} | "
                   f"{r['from_finest_mm']:.1f} | {r['free_flight_mm']:.3f} | {r['pred_error_mm']:.1f} |")
    return "\n".join(out)


COMMAND_SHIFTS = tuple(float(k) * 2.5e-5 for k in range(9))
"""[s] The open command's shifts from the planned release in :func:`command_scan`: 0 to 0.2 ms."""


def command_scan(arm_name: str, timestep: float, shifts=COMMAND_SHIFTS, gripper: GripperSpec | None = None) -> list:
    """The finger release of one study arm's farthest throw for open commands shifted by ``shifts``
    [s] from the planned release, against its prediction: how smoothly MuJoCo's landing follows the
    command (dicts in ms and mm, docs/gripper.md)."""
    from simthrow.model.gripper import gripper as catalogue
    from simthrow.pipeline.throw import plan

    g = gripper if gripper is not None else catalogue("robotiq-2f85", grip_force=20.0)
    arm = Arm.builtin(arm_name)
    traj = plan(arm).trajectory
    t_r = float(traj.release_time)
    fs = finger_scene(arm, g, timestep=timestep, trajectory=traj)
    rows = []
    for shift in shifts:
        t_c = t_r + float(shift)
        run, pred = _finger_throw(fs, traj, t_c)
        rows.append({"arm": arm_name, "timestep_ms": timestep * 1e3, "shift_ms": float(shift) * 1e3,
                     "landing_mm": [float(x) * 1e3 for x in run.landing],
                     "landing_pred_mm": [float(x) * 1e3 for x in pred.landing],
                     **_release_numbers(run, pred, t_c)})
    return rows


def scan_table(rows) -> str:
    """:func:`command_scan` rows as a markdown table."""
    out = ["| arm | step [ms] | command shift [ms] | landing, MuJoCo [mm] | landing, predicted [mm] | "
           "loss after command, MuJoCo / pred. [ms] | caught again | prediction error [mm] |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m, p = r["landing_mm"], r["landing_pred_mm"]
        out.append(f"| {r['arm']} | {r['timestep_ms']:g} | {r['shift_ms']:.3f} | ({m[0]:.1f}, {m[1]:.1f}) | "
                   f"({p[0]:.1f}, {p[1]:.1f}) | {r['delay_ms']:.2f} / {r['delay_pred_ms']:.2f} | "
                   f"{r['recontacts']} | {r['pred_error_mm']:.1f} |")
    return "\n".join(out)


def arm_table(rows) -> str:
    """:func:`arm_rows` as a markdown table."""
    out = ["| arm | step [ms] | weld miss [mm] | delay, MuJoCo / pred. [ms] | landing shift [mm] | "
           "prediction error [mm] | clears (pred.) / free-flight check [mm] | speed diff., MuJoCo / pred. [mm/s] | "
           "spin, fingers / weld [rad/s] | slip, MuJoCo / pred. [mm] | "
           "commanded early by the predicted delay: miss [mm] | "
           "compensated (command shift [ms]): miss, MuJoCo / pred. [mm] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['arm']} | {r['timestep_ms']:g} | {r['weld_miss_mm']:.3f} | {r['delay_ms']:.2f} / "
            f"{r['delay_pred_ms']:.2f} | {r['shift_mm']:.1f} | {r['pred_error_mm']:.1f} | "
            f"{'yes' if r['clears_pred'] else 'no'} / {r['free_flight_mm']:.3f} | {r['dv_mm_s']:.1f} / "
            f"{r['dv_pred_mm_s']:.1f} | {r['spin']:.2f} / {r['spin_weld']:.2f} | "
            f"{r['slip_mm']:.2f} / {r['slip_pred_mm']:.2f} | "
            f"{r['early_miss_mm']:.1f} | ({r['command_shift_ms']:+.2f}) {r['comp_miss_mm']:.1f} / "
            f"{r['comp_pred_miss_mm']:.1f} |")
    return "\n".join(out)


def report() -> str:
    """Every table of docs/gripper.md, measured now."""
    from simthrow.experiments.gripper import grid_table, hold_slip, prediction_grid, slip_onset
    from simthrow.model.gripper import gripper as catalogue

    parts = ["## The prediction on the rig (Robotiq 2F-85 at 20 N)", "", grid_table(prediction_grid()), "",
             "## Slip onset against the hold check", "",
             "| omega [rad/s] | mu | needed squeeze [N] | slip in 0.5 s at 0.95 / 1.05 / 1.25 / 1.5 x needed [mm] |",
             "|---|---|---|---|"]
    for omega in (0.0, 2.0, 3.0):
        for mu in (0.5, 1.0):
            rows = slip_onset(omega, mu, factors=(0.95, 1.05, 1.25, 1.5))
            parts.append(f"| {omega:g} | {mu:g} | {rows[0][1] / 0.95:.3f} | "
                         + " / ".join(f"{r[2] * 1e3:.2f}" for r in rows) + " |")
    parts += ["", "## A hard grasp (20 N, mu 1) held for 1 s", "", "| omega [rad/s] | slip [mm] |", "|---|---|"]
    for omega in (0.0, 2.0, 3.0):
        parts.append(f"| {omega:g} | {hold_slip(catalogue('robotiq-2f85', grip_force=20.0), omega)[0] * 1e3:.5f} |")
    parts += ["", "## The study arms (Robotiq 2F-85 at 20 N, 0.15 m/s)", "", arm_table(arm_rows()),
              "", "## The prediction on the study arms (Robotiq 2F-85 at 20 N, RK4 1 ms)", "",
              prediction_table(prediction_rows()),
              "", "## The finger release against the timestep (Robotiq 2F-85 at 20 N, 0.15 m/s)", "",
              step_table(step_rows()),
              "", "## The finger release against the command time", "",
              scan_table(command_scan("rrr", 1e-3) + command_scan("6r", 1e-3))]
    return "\n".join(parts)
