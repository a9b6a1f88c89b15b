"""The gripper: the catalogue, the fingers and the cup in MuJoCo, the hold check, the release
prediction, measured on the constant-speed rig of simthrow.experiments.gripper."""

import math

import mujoco
import numpy as np
import pytest

from simthrow.errors import InputError
from simthrow.experiments.gripper import (
    BALL_MASS,
    BALL_RADIUS,
    RIG_FRAME,
    RIG_HOLD_FROM,
    Spin,
    hold_slip,
    prediction_grid,
    rig_spec,
    run_rig,
)
from simthrow.model.gripper import GRIPPERS, RELEASE_SUBSTEPS, add_cup, cup_holds, gripper
from simthrow.model.kinematics import SerialChain
from simthrow.simulate.grasp import CupRelease, creep, grasp_check, hand_motion

G = 9.81


def test_catalogue_carries_the_datasheet_numbers_and_takes_overrides():
    robotiq, franka = GRIPPERS["robotiq-2f85"], GRIPPERS["franka-hand"]
    assert (robotiq.stroke, robotiq.speed_range, robotiq.force_range) == (0.085, (0.020, 0.150), (20.0, 235.0))
    assert (franka.stroke, franka.open_speed, franka.grip_force) == (0.080, 0.100, 70.0)
    g = gripper("robotiq-2f85", grip_force=50.0, open_speed=0.05, latency=0.03, friction=0.4)
    assert (g.grip_force, g.open_speed, g.latency, g.friction) == (50.0, 0.05, 0.03, 0.4)
    assert g.outside_datasheet() == []
    assert len(gripper("robotiq-2f85", grip_force=300.0).outside_datasheet()) == 1
    with pytest.raises(InputError):
        gripper("robotiq-2f85", grip_force=-1.0)
    with pytest.raises(InputError):
        gripper("nonesuch")


def test_pad_force_falls_linearly_from_the_squeeze_to_zero_at_the_loosening_time():
    g = gripper("robotiq-2f85", grip_force=20.0, open_speed=0.05, latency=0.01)
    t0 = g.latency + g.loosening_time()
    assert g.loosening_time() == pytest.approx(2 * 20.0 / (g.servo_stiffness * 0.05), rel=1e-12)
    assert g.pad_force(0.005) == 20.0
    assert g.pad_force(g.latency + 0.5 * g.loosening_time()) == pytest.approx(10.0, rel=1e-12)
    assert g.pad_force(t0 + 1e-9) == 0.0


def test_grasp_check_needs_the_closed_form_squeeze_on_a_turning_link():
    spec = rig_spec()
    model = spec.compile()
    chain = SerialChain(model, "tool")
    g = gripper("robotiq-2f85", friction=0.7)
    omega = 2.5
    motion = hand_motion(model, chain, Spin(omega), np.linspace(0, 1, 7), RIG_FRAME)
    check = grasp_check(motion, g, BALL_MASS, model.opt.gravity)
    # centripetal omega^2 R and the weight, both in the plane of the finger faces
    assert check.needed_force == pytest.approx(BALL_MASS * math.hypot(omega ** 2, G) / (2 * 0.7), rel=1e-9)
    assert check.axial_peak == pytest.approx(0.0, abs=1e-12)
    assert check.holds
    weak = grasp_check(motion, g.with_overrides(grip_force=0.5 * check.needed_force), BALL_MASS, model.opt.gravity)
    assert not weak.holds and "squeeze" in weak.reason


def test_hard_grasp_at_rest_does_not_slip():
    slip, check = hold_slip(gripper("robotiq-2f85", grip_force=20.0), 0.0, duration=1.0)
    assert check.holds
    assert slip < 1e-5


def test_grasp_check_fails_where_mujocos_ball_slips_at_rest():
    probe = gripper("robotiq-2f85", friction=0.5)
    needed = hold_slip(probe, 0.0, duration=0.01)[1].needed_force
    lost, check_lost = hold_slip(probe.with_overrides(grip_force=0.95 * needed), 0.0, duration=0.5)
    held, check_held = hold_slip(probe.with_overrides(grip_force=1.05 * needed), 0.0, duration=0.5)
    assert not check_lost.holds and lost > 5e-3
    assert check_held.holds and held < 1e-4


def test_weld_mechanism_lets_go_at_the_command_with_the_hands_state():
    run = run_rig(None, 3.0, 0.2)
    assert run.release.contact_loss_time == run.release.command_time == 0.2
    assert np.linalg.norm(run.release.velocity_difference) < 1e-4
    assert np.linalg.norm(run.landing_from_state - run.landing) < 1e-6


def test_vacuum_flight_from_the_measured_contact_loss_lands_where_mujocos_ball_does():
    g = gripper("robotiq-2f85", grip_force=20.0, open_speed=0.15)
    run = run_rig(g, 3.0, 0.2)
    assert run.kick_after_loss < 1e-9  # nothing touched the ball after the loss
    assert np.linalg.norm(run.landing_from_state - run.landing) < 1e-3
    assert run.prediction is not None and run.prediction.clears
    assert run.release.contact_loss_time > run.release.command_time


def test_prediction_agrees_with_mujoco_within_its_stated_error():
    rows = prediction_grid(omegas=(2.0, 3.0), open_speeds=(0.1, 0.15), frictions=(0.5,))
    for r in rows:
        assert r.run.prediction.clears
        assert 0.0 <= r.loss_time_error <= 3e-3  # MuJoCo's fingers lag the quasi-static model
        assert r.landing_error < 7e-3


def test_on_the_rr_the_prediction_lands_within_5_mm_of_mujoco_across_opening_speeds_and_frictions():
    """The study RR's farthest throw at 1 ms, the fingers commanded at the planned release, opening at
    0.05-0.15 m/s with mu 0.5 and 1: the prediction (creep included) lands within its stated 5 mm of
    MuJoCo's ball (0.7-4.4 mm measured, docs/gripper.md), and the loss within 2 ms of its instant."""
    from simthrow.experiments.gripper_arms import prediction_rows

    rows = prediction_rows(arms=("rr",))
    assert len(rows) == 6
    for r in rows:
        assert r["clears_pred"] and r["recontacts"] == 0 and r["free_flight_mm"] < 1e-3
        assert abs(r["delay_ms"] - r["delay_pred_ms"]) <= 2.0, r
        assert r["pred_error_mm"] < 5.0, r


@pytest.mark.parametrize("timestep", [1e-3, 2.5e-4])
def test_the_predicted_creep_is_the_closed_form_on_the_rig_and_mujocos_slip(timestep):
    """A ball held on the rig's circle (radius 1 m, omega 3 rad/s) creeps outward, along the
    approach axis, at a_c / b = omega^2 R h_c / 2 (the friction rows leave out Jdot qd; h_c, the
    fingers' sub-step, h / RELEASE_SUBSTEPS); the prediction's creep is that closed form, and it is
    MuJoCo's slip before the command."""
    omega, radius, t_cmd = 3.0, 1.0, 0.2
    spec = rig_spec(timestep)
    model = spec.compile()
    chain = SerialChain(model, "tool")
    b = 2.0 / (timestep / RELEASE_SUBSTEPS)
    c = creep(model, chain, Spin(omega), RIG_FRAME, RIG_HOLD_FROM, t_cmd, b)
    closed = omega ** 2 * radius / b * (t_cmd - RIG_HOLD_FROM)  # 0.042 mm at 1 ms
    np.testing.assert_allclose(c, [0.0, 0.0, closed], rtol=1e-9, atol=1e-12)
    run = run_rig(gripper("robotiq-2f85", grip_force=20.0), omega, t_cmd, timestep=timestep)
    assert run.prediction is not None
    assert run.prediction.hold_slip == pytest.approx(closed, rel=1e-9)
    assert run.release.slip == pytest.approx(closed, rel=0.02)


def test_prediction_flags_the_trailing_pad_catching_a_slowly_released_ball():
    run = run_rig(gripper("robotiq-2f85", grip_force=20.0, open_speed=0.05), 3.0, 0.2)
    assert run.prediction is not None and not run.prediction.clears
    assert run.kick_after_loss > 0.01


def test_cup_holds_check_finds_an_axis_or_says_why_not():
    t = np.linspace(0, 1, 50)
    cone = np.stack([0.3 * np.sin(5 * t), 0.3 * np.cos(3 * t), np.full_like(t, 1.0)], axis=1) * G
    fit = cup_holds(t, cone)
    assert fit.holds and fit.axis[2] > 0.9 and fit.margin > 0.9
    turning = np.stack([np.cos(4 * t), np.zeros_like(t), np.sin(4 * t)], axis=1) * G  # 229 deg
    bad = cup_holds(t, turning)
    assert not bad.holds and "wrist" in bad.reason


def test_ball_rests_in_a_cup_at_rest():
    spec = rig_spec(weld=True)
    names = add_cup(spec, "link", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], BALL_RADIUS)
    model = spec.compile()
    data = mujoco.MjData(model)
    cup = CupRelease(model, names, hold_from=0.05)
    mujoco.mj_forward(model, data)
    cup.prepare(model, data)
    for k in range(500):
        cup.control(data, k * model.opt.timestep)
        mujoco.mj_step(model, data)
    assert cup.slip < 1e-4
    mujoco.mj_forward(model, data)
    assert cup.contact_force(model, data) == pytest.approx(BALL_MASS * G, rel=1e-3)


def test_hand_motion_agrees_with_finite_differences_on_the_rrr_arm():
    from dataclasses import replace

    from simthrow import Arm
    from simthrow.trajectory.throw import plan_throw

    arm = Arm.builtin("rrr")  # spatial: the later axes turn with the earlier joints
    limits = replace(arm.limits, accel=np.full(3, 5.0), jerk=np.full(3, 50.0))
    traj = plan_throw([0.3, -0.5, 0.8], [2.0, -1.5, 1.0], limits)
    model = arm.model
    chain = arm.chain
    t = np.array([0.3, 0.6, 0.9]) * traj.release_time
    eps = 1e-6
    mo, lo, hi = (hand_motion(model, chain, traj, t + d) for d in (0.0, -eps, eps))
    np.testing.assert_allclose(mo.acceleration, (hi.velocity - lo.velocity) / (2 * eps), atol=1e-5)
    np.testing.assert_allclose(mo.alpha, (hi.omega - lo.omega) / (2 * eps), atol=1e-4)
    for k in range(t.size):  # dR/dt = [w]x R
        dr = (hi.rotation[k] - lo.rotation[k]) / (2 * eps) @ mo.rotation[k].T
        np.testing.assert_allclose([dr[2, 1], dr[0, 2], dr[1, 0]], mo.omega[k], atol=1e-6)


def test_ball_state_matches_mujocos_object_velocity():
    from simthrow.simulate.grasp import WeldRelease

    model = rig_spec(weld=True).compile()
    data = mujoco.MjData(model)
    mech = WeldRelease(model)
    quat = np.array([0.8, 0.2, -0.5, 0.3])
    data.qpos[mech.qadr + 3:mech.qadr + 7] = quat / np.linalg.norm(quat)
    data.qvel[mech.vadr:mech.vadr + 6] = [0.3, -1.2, 2.0, 4.0, -1.0, 2.5]
    mujoco.mj_forward(model, data)
    _, v, w = mech.ball_state(data)
    res = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, mech.ball, res, 0)
    np.testing.assert_allclose(w, res[:3], atol=1e-12)
    np.testing.assert_allclose(v, res[3:], atol=1e-12)


def test_the_arm_loop_with_the_weld_lands_where_the_rollout_does():
    from simthrow import Arm, plan
    from simthrow.experiments.gripper_arms import loop, weld_mechanism, weld_scene
    from simthrow.simulate.rollout import simulate

    arm = Arm.builtin("rr")
    traj = plan(arm).trajectory
    scene = weld_scene(arm)
    ours = loop(scene, traj, weld_mechanism(scene), traj.release_time)
    theirs = simulate(arm, traj, scene=scene)
    np.testing.assert_allclose(ours.landing, theirs.landing_point, atol=1e-9)
    np.testing.assert_allclose(ours.release.ball_velocity, theirs.ball_release_velocity, atol=1e-12)


def test_predicted_slide_matches_the_closed_form_of_a_linearly_loosening_grip_at_rest():
    # At rest the in-plane demand is the weight, m g, fixed in the hand. With N(t) falling at
    # k = kp v / 2 the slide starts when 2 mu N = m g and lasts tau = m g / (2 mu k) until N = 0:
    # it covers g tau^2 / 6 and ends g tau / 2 faster than the hand.
    g = gripper("robotiq-2f85", grip_force=2.0, open_speed=0.002, friction=0.5)
    model = rig_spec().compile()
    chain = SerialChain(model, "tool")
    from simthrow.simulate.grasp import predict_finger_release

    p = predict_finger_release(model, chain, Spin(0.0), g, RIG_FRAME, BALL_MASS, 0.1, dt=1e-5)
    k = g.servo_stiffness * g.open_speed / 2
    tau = BALL_MASS * G / (2 * g.friction * k)
    assert p.slip_start_time == pytest.approx(p.contact_loss_time - tau, abs=2e-5)
    np.testing.assert_allclose(p.slide, [0.0, 0.0, -G * tau ** 2 / 6], atol=1e-3 * G * tau ** 2 / 6)
    np.testing.assert_allclose(p.velocity_difference, [0.0, 0.0, -G * tau / 2], atol=1e-3 * G * tau / 2)


def test_the_command_scan_predicts_each_shifted_command_by_itself():
    """gripper_arms.command_scan moves the open command: each row's prediction is for that command,
    so its contact loss comes the pads' loosening time 2 F / (kp v) after it (13.33 ms) whatever the
    shift, and MuJoCo's loss follows the command too (within 2 ms of the prediction)."""
    from simthrow.experiments.gripper_arms import command_scan

    rows = command_scan("rr", 1e-3, shifts=(0.0, 1e-3))
    loosen = gripper("robotiq-2f85", grip_force=20.0).loosening_time() * 1e3
    for r in rows:
        assert r["delay_pred_ms"] == pytest.approx(loosen, abs=1e-6)
        assert abs(r["delay_ms"] - r["delay_pred_ms"]) <= 2.0
    assert rows[0]["landing_pred_mm"] != rows[1]["landing_pred_mm"]
