"""`validate --gripper`: the weld stays today's validation to the bit, and a release by the fingers is
measured in the simulation (contact loss, the ball's state there) and checked against independent
computations: the vacuum flight of the measured state, the pads' quasi-static loosening time, the
gripper's latency, and the hold check's threshold."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from simthrow.cli import main
from simthrow.errors import InputError, ModelError
from simthrow.flight.vacuum import landing_point
from simthrow.model.arm import Arm
from simthrow.model.gripper import GripperChoice, gripper
from simthrow.model.scene import build_scene, find_ball
from simthrow.pipeline import ThrowConfig, run
from simthrow.pipeline.gripper_release import gripper_setup
from simthrow.pipeline.throw import plan
from simthrow.simulate.grasp import WeldRelease
from simthrow.simulate.release import ReleaseTiming
from simthrow.simulate.rollout import simulate


@pytest.fixture(scope="module")
def rr_arm():
    return Arm.builtin("rr")


SQUEEZE = 20.0
"""[N] The pads' squeeze of the RR throws below (the rig's of docs/gripper.md)."""


def _json(argv, capsys) -> tuple:
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def _without_timings(d: dict) -> dict:
    d = dict(d)
    d.pop("timings")
    d["planned"] = {k: v for k, v in d["planned"].items() if k != "solve_time"}
    return d


def test_gripper_weld_is_todays_validation_to_the_bit(capsys):
    code, weld = _json(["validate", "--arm", "6r", "--gripper", "weld", "--json"], capsys)
    _, default = _json(["validate", "--arm", "6r", "--json"], capsys)
    assert code == 0
    assert _without_timings(weld) == _without_timings(default)
    assert weld["landing_error"] == 2.79761843232343e-05  # the shipped 6R's validation (0.0280 mm)
    assert weld["planned"]["distance"] == 5.0825987949194475  # simthrow rsop --arm 6r
    assert "weld_landing" not in weld and "gripper" not in weld


def test_the_weld_as_a_mechanism_is_the_rollouts_own_release(rr_arm):
    """WeldRelease through the rollout's mechanism path gives the default path's landing exactly."""
    traj = plan(rr_arm).trajectory
    scene = build_scene(rr_arm, timestep=1e-3, integrator="rk4")
    default = simulate(rr_arm, traj, scene=scene)
    mech = WeldRelease(scene.model, site=scene.chain.site, ball_body=scene.model.body(scene.ball.body_id).name)
    via = simulate(rr_arm, traj, scene=scene, mechanism=mech)
    assert np.array_equal(via.landing_point, default.landing_point)
    assert via.release_index == default.release_index and via.release_state.mechanism == "weld"
    assert via.release_state.contact_loss_time == via.release_state.command_time == default.release_time


@pytest.fixture(scope="module")
def finger_runs():
    arm = Arm.builtin("rr")
    runs = {}
    for latency in (0.0, 0.005):
        choice = GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE, latency=latency))
        runs[latency] = run(arm, ThrowConfig(gripper=choice))
    runs["weld"] = run(arm, ThrowConfig())
    choice = GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE))
    runs["compensated"] = run(arm, ThrowConfig(gripper=choice, release=ReleaseTiming(compensate=True)))
    return runs


def test_a_finger_throw_loses_contact_after_the_pads_loosen(finger_runs):
    report = finger_runs[0.0]
    st = report.gripper_release
    spec = report.gripper["fingers"]
    assert st.mechanism == "fingers" and spec["grip_force"] == SQUEEZE
    assert st.command_time == report.trajectory.release_time  # commanded at the planned instant
    loosen = gripper("robotiq-2f85", grip_force=SQUEEZE).loosening_time()  # 2 F / (kp v): 13.3 ms
    delay = st.contact_loss_time - st.command_time
    # The pad hangs on to the ball for 1-3 ms after its quasi-static force reaches zero (docs/gripper.md).
    assert loosen <= delay <= loosen + 3e-3, (delay, loosen)
    # a latency delays the whole opening by itself, to the step
    delayed = finger_runs[0.005].gripper_release
    assert abs((delayed.contact_loss_time - delayed.command_time) - delay - 0.005) <= 1.01e-3


def test_the_predicted_creep_before_the_command_is_mujocos_slip(finger_runs):
    """The held ball creeps against the velocity-product part of the hand's acceleration (-P Jdot qd
    / b, the prediction's creep, integrated over the wind-up, b = 2 / h_c at the fingers' sub-step
    h_c = h / 16): on the RR at 1 ms about 0.13 mm, which MuJoCo's slip before the command matches
    within 3 %."""
    for latency in (0.0, 0.005):
        report = finger_runs[latency]
        measured = report.gripper_release.slip
        predicted = report.gripper["prediction"]["slip"]
        assert measured > 1e-4
        assert predicted == pytest.approx(measured, rel=0.03), (predicted, measured)
        # and the ball leaves from where it crept to: its offset from the tool point at the loss
        st = report.gripper_release
        offset = np.asarray(st.ball_position) - np.asarray(st.hand_position)
        slide = np.asarray(report.gripper["prediction"]["slide"])
        assert np.linalg.norm(offset) > 1e-4
        assert np.linalg.norm(slide - offset) < 0.1 * np.linalg.norm(offset), (slide, offset)


def test_the_measured_contact_loss_state_flies_to_mujocos_landing(finger_runs):
    for latency in (0.0, 0.005):
        report = finger_runs[latency]
        st = report.gripper_release
        point = np.asarray(landing_point(st.ball_position, st.ball_velocity))
        assert np.linalg.norm(point - report.landing) <= 1e-3
        assert np.allclose(st.velocity_difference, st.ball_velocity - st.hand_velocity, rtol=0, atol=1e-12)


def test_the_weld_landing_is_the_weld_validation_beside_the_fingers(finger_runs):
    report, weld = finger_runs[0.0], finger_runs["weld"]
    assert np.array_equal(report.weld_landing, weld.landing)
    assert np.linalg.norm(report.landing - report.weld_landing) > 1e-3  # the gripper moves the landing
    # the landing error stays against the planned landing: the honest verdict fails the 1 mm bound
    planned = np.asarray(report.planned.landing)
    assert report.landing_error == pytest.approx(float(np.linalg.norm(report.landing - planned)), abs=0)
    assert not report.passed and "landing_error" in [c.name for c in report.verdict.failed()]
    d = report.to_dict()
    assert d["release"]["mechanism"] == "fingers" and d["release"]["contact_loss_time"] == st_time(report)
    for key in ("command_time", "ball_position", "ball_velocity", "ball_angular_velocity", "hand_velocity",
                "velocity_difference", "slip"):
        assert key in d["release"]
    assert d["weld_landing"]["landing"] == list(weld.landing)
    grasp = [c for c in report.verdict.checks if c.name == "grasp"]
    assert len(grasp) == 1 and grasp[0].passed and grasp[0].bound == SQUEEZE


def st_time(report) -> float:
    return report.gripper_release.contact_loss_time


def test_the_grasp_check_fails_below_the_squeeze_the_wind_up_needs(rr_arm):
    traj = plan(rr_arm).trajectory
    scene = build_scene(rr_arm, timestep=1e-3, integrator="rk4")
    setup = gripper_setup(scene, GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE)), traj)
    needed = setup.needed
    assert setup.holds and 0 < needed < SQUEEZE
    # twice the friction halves the squeeze needed (|D| / (2 mu))
    slick = gripper_setup(scene, GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE,
                                                                   friction=2.0)), traj)
    assert slick.needed == pytest.approx(needed / 2.0, rel=1e-12)
    weak = gripper_setup(scene, GripperChoice("fingers", gripper("robotiq-2f85", grip_force=0.9 * needed)), traj)
    assert not weak.holds and f"{needed:.2f} N per pad" in weak.what


def test_only_the_grippers_own_contact_pairs_may_touch_the_ball(rr_arm):
    traj = plan(rr_arm).trajectory
    scene = build_scene(rr_arm, timestep=1e-3, integrator="rk4")
    setup = gripper_setup(scene, GripperChoice("fingers", gripper("robotiq-2f85")), traj)
    model = setup.scene.model
    assert model.npair == 2
    with pytest.raises(ModelError, match="involves the ball"):
        find_ball(model, setup.scene.chain)
    with pytest.raises(ModelError, match="involves the ball"):
        find_ball(model, setup.scene.chain, pairs=(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_PAIR, 0),))
    assert find_ball(model, setup.scene.chain, pairs=("gripper_contact_neg", "gripper_contact_pos")).mass > 0


@pytest.mark.parametrize("argv, phrase", [
    (["--grip-force", "20"], "--grip-force goes with --gripper fingers"),
    (["--gripper", "weld", "--open-speed", "0.1", "--friction", "1"], "--open-speed, --friction go with"),
    (["--gripper", "cup", "--gripper-latency", "0.01"], "not with --gripper cup"),
    (["--gripper", "fingers", "--friction", "0"], "argument --friction: must be finite and positive"),
    (["--gripper", "fingers", "--grip-force", "-1"], "argument --grip-force"),
    (["--gripper", "nosuch"], "argument --gripper: invalid choice"),
    (["--gripper", "fingers", "--controller", "position", "--rate", "500"], "computed torque only"),
    (["--gripper", "fingers", "--release-latency", "0.01"], "has its own timing"),
    (["--gripper", "cup", "--compensate"], "no open command to send early"),
])
def test_bad_gripper_options_are_one_line_and_exit_2(argv, phrase, capsys):
    assert main(["validate", "--arm", "rr", *argv]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and phrase in lines[0] and "Traceback" not in captured.err, captured.err
    assert captured.out == ""


def test_the_gripper_choice_is_checked_on_construction():
    with pytest.raises(InputError, match="unknown gripper"):
        ThrowConfig(gripper="tongs")
    with pytest.raises(InputError, match="do not apply"):
        GripperChoice("cup", gripper("franka-hand"))
    assert ThrowConfig(gripper="fingers").gripper.fingers.name == "robotiq-2f85"
    assert ThrowConfig().gripper.weld


def test_compensate_times_the_command_by_the_prediction_and_aims_the_throw_onto_the_plan(finger_runs):
    """--compensate: the command goes out early by the delay predicted for the throw that ran, at any
    instant (not rounded to a step), and the throw is aimed again until MuJoCo's gripper-released
    ball lands on the first plan's landing (the target). Checked against the plain run: the target
    is its planned landing, the miss is measured from it, and it ends within the stopping bound
    though the uncompensated fingers miss by more than 15 mm."""
    from simthrow.pipeline.gripper_release import COMPENSATION_STOP, command_lead, gripper_setup

    plain, comp = finger_runs[0.0], finger_runs["compensated"]
    c = comp.compensation
    target = np.asarray(plain.planned.landing)
    assert np.array_equal(np.asarray(c["target"]), target)
    assert comp.landing_error == pytest.approx(float(np.linalg.norm(comp.landing - target)), abs=0)
    assert plain.landing_error > 15e-3 and comp.landing_error <= COMPENSATION_STOP < c["steps"][0]["miss"]
    assert c["miss"] == comp.landing_error and c["steps"][-1]["miss"] == comp.landing_error
    assert comp.passed and "landing error" not in " ".join(ch.name for ch in comp.verdict.failed())
    # the first step is the plan itself; on the RR every throw improves on the last (the gripper's miss
    # changes little with the aim point), so each later one is aimed at the last aim minus the last miss
    assert np.array_equal(np.asarray(c["steps"][0]["aim_point"]), target)
    misses = [s["miss"] for s in c["steps"]]
    assert all(b < a for a, b in zip(misses, misses[1:])) and len(misses) <= 4
    for a, b in zip(c["steps"], c["steps"][1:]):
        expected = np.asarray(a["aim_point"]) - (np.asarray(a["landing"]) - target)
        assert np.allclose(b["aim_point"], expected, rtol=0, atol=1e-12)
    # the aimed throw that ran lands (in its own plan) at the last aim point
    assert np.linalg.norm(np.asarray(comp.planned.landing) - np.asarray(c["aim_point"])) <= 1e-6
    # the command: early by the delay predicted for that throw's own plan, not rounded
    setup = gripper_setup(build_scene(Arm.builtin("rr"), timestep=1e-3, integrator="rk4"),
                          GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE)), comp.trajectory)
    lead, predicted = command_lead(setup, comp.trajectory)
    t_r = comp.trajectory.release_time
    assert comp.gripper_release.command_time == pytest.approx(t_r - lead, abs=1e-12)
    assert lead == pytest.approx(predicted.contact_loss_time - t_r, abs=0) and lead > 0.01
    assert comp.gripper["prediction"]["command_time"] == pytest.approx(comp.gripper_release.command_time, abs=1e-12)
    # the contact is lost near the planned release: late by the pads' hang-on of 1-3 ms at most
    assert 0.0 <= comp.gripper_release.contact_loss_time - t_r <= 3e-3
    assert comp.release.compensated and comp.to_dict()["release"]["compensated"]
    assert comp.to_dict()["compensation"]["target"] == list(target)
    # beside it, the first plan commanded at its planned instant: the plain throw's landing error exactly
    assert comp.release_landing_errors[False] == plain.landing_error
    assert comp.release_landing_errors[True] == comp.landing_error


def test_a_cup_throw_flies_from_its_last_contact_loss(rr_arm):
    """The RR's cup catches the ball again after the first loss (it rattles in the cup while the hand
    brakes): the state that flies is the last loss's, and its vacuum flight is MuJoCo's landing."""
    report = run(rr_arm, ThrowConfig(gripper="cup"))
    r, st = report.rollout, report.gripper_release
    assert st.mechanism == "cup" and r.recontacts
    assert r.first_contact_loss < r.recontacts[0] <= r.recontacts[-1] < st.contact_loss_time == r.release_time
    point = np.asarray(landing_point(st.ball_position, st.ball_velocity))
    assert np.linalg.norm(point - report.landing) <= 1e-3
    grasp = [c for c in report.verdict.checks if c.name == "grasp"]
    assert len(grasp) == 1 and grasp[0].unit == "cosine" and grasp[0].passed == (grasp[0].value > 0)
    assert report.to_dict()["release"]["recontacts"] == list(r.recontacts)


def test_a_pad_that_strikes_the_ball_after_the_loss_is_seen_within_a_step():
    """On the RRR at 20 N with the datasheet's slowest opening (0.02 m/s) the trailing pad swings into
    the free ball within the step after the loss: the free ball's velocity change over that step is
    not g h, the strike is recorded, and the state that flies is the one after it."""
    choice = GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE, open_speed=0.02))
    report = run(Arm.builtin("rrr"), ThrowConfig(gripper=choice))
    r, st = report.rollout, report.gripper_release
    assert r.recontacts and r.first_contact_loss < r.recontacts[0] <= st.contact_loss_time
    point = np.asarray(landing_point(st.ball_position, st.ball_velocity))
    assert np.linalg.norm(point - report.landing) <= 1e-3


def test_the_validation_throws_as_the_study_loop_does(finger_runs):
    """The rollout with the fingers against the study's own computed-torque loop
    (simthrow.experiments.gripper_arms.loop), on the same plan, gripper and frame: the same contact
    loss and landing, with the command at the planned instant and early by the predicted delay (the
    compensated throw's fingers where its first throw's plan put them)."""
    from simthrow.experiments.gripper_arms import finger_mechanism, finger_scene, loop

    for key in (0.0, "compensated"):
        report = finger_runs[key]
        spec = gripper("robotiq-2f85", grip_force=SQUEEZE)
        frame = np.asarray(report.gripper["frame_in_holder"])
        fs = finger_scene(Arm.builtin("rr"), spec, timestep=1e-3, trajectory=report.trajectory,
                          frame=None if key == 0.0 else frame)
        assert np.array_equal(fs.frame, frame)
        st = report.gripper_release
        ref = loop(fs.scene, report.trajectory, finger_mechanism(fs), st.command_time)
        assert ref.release.contact_loss_time == pytest.approx(st.contact_loss_time, abs=1e-12)
        assert np.linalg.norm(ref.landing - report.landing) <= 1e-9


def test_a_grip_below_the_needed_squeeze_loses_the_ball_and_fails_the_grasp_check(capsys):
    code = main(["validate", "--arm", "rr", "--gripper", "fingers", "--grip-force", "0.5", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 1 and not d["passed"]
    grasp = [c for c in d["verdict"]["checks"] if c["name"] == "grasp"][0]
    assert not grasp["passed"] and grasp["bound"] == 0.5 and grasp["value"] > 0.5
    assert f"a squeeze of {grasp['value']:.2f} N per pad" in grasp["what"]
    # MuJoCo's ball is gone from the fingers before the command and never reaches the landing plane:
    # the failed report still holds the grasp check and the gripper
    simulation = [c for c in d["verdict"]["checks"] if c["name"] == "simulation"][0]
    assert not simulation["passed"] and d["landing_error"] is None
    assert d["gripper"]["mechanism"] == "fingers" and d["gripper"]["hold"]["needed_force"] == grasp["value"]


def test_a_torque_feasible_plan_carries_the_gripper():
    """With a gripper the torque-feasible search's inverse dynamics carry it: the planning scene
    weighs the fingers more than the run's scene, and the UR5e's fingers (2 x 0.1 kg at the hand)
    make its torque-feasible scale smaller than the weld's 0.3419767510900395 (the study baseline),
    since the same motors now move more mass; the plan says so."""
    import mujoco as mj

    from simthrow.pipeline.gripper_release import planning_scene
    from simthrow.pipeline.throw import scene_for

    arm = Arm.builtin("ur5e")
    choice = GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE))
    scene = scene_for(arm, ThrowConfig())
    carried = planning_scene(scene, choice)
    added = float(np.sum(carried.model.body_mass) - np.sum(scene.model.body_mass))
    assert added >= 2 * choice.fingers.finger_mass - 1e-12
    assert mj.mj_name2id(carried.model, mj.mjtObj.mjOBJ_BODY, "gripper") >= 0
    planned = plan(arm, ThrowConfig(torque_feasible=True, gripper=choice))
    assert planned.torque_scale < 0.3419767510900395
    assert any("carry the fingers" in n for n in planned.notes)


@pytest.mark.parametrize("latency", [0.0, 0.01])
@pytest.mark.parametrize("name", ["rrr", "6r"])
def test_the_finger_axis_keeps_the_free_ball_off_the_trailing_pad(name, latency):
    """The finger axis is perpendicular to a_hand - g at the release (both pads let go together) and,
    within that plane, the one along which the free ball strays least after a loss anywhere in the
    gripper's delay. Along it the free path drifts less than along the axis nearest the hand's
    angular velocity, and in MuJoCo no pad catches the ball again after the uncompensated release,
    also when the fingers start 10 ms late (fitted to the planned release alone, the axis lets the
    pad catch both): the measured contact-loss state, flown in vacuum, lands where MuJoCo's ball
    does."""
    from simthrow.simulate.grasp import _free_paths, finger_frame_from_plan, hand_motion

    arm = Arm.builtin(name)
    spec = gripper("robotiq-2f85", grip_force=SQUEEZE, open_speed=0.15, latency=latency)
    traj = plan(arm).trajectory
    scene = build_scene(arm)
    frame = finger_frame_from_plan(scene.model, scene.chain, traj, spec)
    assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    mo = hand_motion(scene.model, scene.chain, traj, [traj.release_time])
    rot = mo.rotation[0]
    f = rot.T @ (mo.acceleration[0] - scene.model.opt.gravity)
    w = rot.T @ mo.omega[0]
    assert abs(frame[:, 0] @ f) <= 1e-9 * np.linalg.norm(f)
    assert frame[:, 2] @ f == pytest.approx(-np.linalg.norm(f), rel=1e-12)  # the approach axis opposite f
    nearest_w = w - (w @ f) * f / (f @ f)
    nearest_w /= np.linalg.norm(nearest_w)
    path = _free_paths(scene.model, scene.chain, traj, spec)
    assert np.sum((path @ frame[:, 0]) ** 2) < 0.5 * np.sum((path @ nearest_w) ** 2)

    report = run(arm, ThrowConfig(gripper=GripperChoice("fingers", spec)))
    r, st = report.rollout, report.gripper_release
    assert r.recontacts == () and r.first_contact_loss == st.contact_loss_time
    point = np.asarray(landing_point(st.ball_position, st.ball_velocity))
    assert np.linalg.norm(point - report.landing) <= 1e-6


def test_on_a_planar_arm_the_finger_axis_is_the_normal_of_the_arms_plane(rr_arm):
    """The RR moves in a vertical plane: the free ball's path stays in it, and the finger axis is its
    normal, the hinges' axis."""
    from simthrow.simulate.grasp import finger_frame_from_plan

    spec = gripper("robotiq-2f85", grip_force=SQUEEZE, open_speed=0.15)
    traj = plan(rr_arm).trajectory
    scene = build_scene(rr_arm)
    frame = finger_frame_from_plan(scene.model, scene.chain, traj, spec)
    data = mujoco.MjData(scene.model)
    data.qpos[scene.chain.qpos_adr] = traj.sample(traj.release_time)[0]
    mujoco.mj_kinematics(scene.model, data)
    holder = int(scene.model.site_bodyid[scene.chain.site_id])
    axis_world = data.xmat[holder].reshape(3, 3) @ frame[:, 0]
    hinge = data.xaxis[scene.chain.joint_ids[0]]
    assert abs(axis_world @ hinge) == pytest.approx(1.0, abs=1e-9)


def test_the_study_loop_follows_a_catch_after_the_first_loss():
    """On the 6R opening at 0.02 m/s the trailing pad strikes the ball once more after the first
    contact loss (docs/gripper.md). The study loop then flies the last loss, as the rollout does: its
    vacuum flight lands where MuJoCo's ball does (it does not when the first loss is kept)."""
    from simthrow.experiments.gripper_arms import finger_mechanism, finger_scene, loop

    arm = Arm.builtin("6r")
    traj = plan(arm).trajectory
    fs = finger_scene(arm, gripper("robotiq-2f85", grip_force=SQUEEZE, open_speed=0.02), timestep=1e-3,
                      trajectory=traj)
    run = loop(fs.scene, traj, finger_mechanism(fs), float(traj.release_time))
    assert len(run.recontacts) >= 1
    assert run.release.contact_loss_time > run.first_contact_loss
    assert np.linalg.norm(run.landing_from_state - run.landing) < 1e-6


def test_the_text_report_gives_the_measured_and_the_predicted_slip(capsys):
    """`validate --gripper fingers` prints the slip before the command twice: MuJoCo's (the gripper
    line) and the prediction's creep (the predicted line); on the RR at 1 ms they agree within 3 %
    (0.13 mm)."""
    import re

    code = main(["validate", "--arm", "rr", "--gripper", "fingers", "--grip-force", str(SQUEEZE)])
    out = capsys.readouterr().out
    assert code == 1  # a measured release fails the 1 mm bound against the planned landing
    measured = re.search(r"gripper .*slip before the command ([0-9.]+) mm", out)
    predicted = re.search(r"predicted .*slip before the command ([0-9.]+) mm", out)
    assert measured and predicted, out
    assert float(predicted.group(1)) == pytest.approx(float(measured.group(1)), rel=0.03)
    assert float(measured.group(1)) > 0.1


@pytest.mark.parametrize("name", ["rr", "rrr", "6r"])
def test_the_predicted_release_lands_within_5_mm_of_mujocos_and_follows_the_command(name):
    """The prediction holds the pads rigid; MuJoCo's pads are stepped at h / 16 while they hold the
    ball, with contacts of time constant 4 h / 16 whose impedance starts at zero. At the validation's
    1 ms step the finger release of each study arm's farthest throw (20 N, 0.15 m/s, mu 1) comes
    within 0.5 ms of the predicted contact loss and lands within 5 mm of the predicted landing
    (0.7 / 3.1 / 2.7 mm measured, docs/gripper.md). Moving the command by 0.025 and 0.05 ms moves
    MuJoCo's landing as it moves the prediction's (1.3 mm per 0.025 ms on the 6R), to 0.1 mm: with
    the earlier impedance, 0.995 from the first touch, the pads struck the sliding ball again and
    again as they let go, and one 0.025 ms shift moved the 6R's landing by 21 mm."""
    from simthrow.experiments.gripper_arms import finger_mechanism, finger_scene, loop
    from simthrow.simulate.grasp import predict_finger_release

    arm = Arm.builtin(name)
    traj = plan(arm).trajectory
    t_r = float(traj.release_time)
    g = gripper("robotiq-2f85", grip_force=SQUEEZE)
    fs = finger_scene(arm, g, timestep=1e-3, trajectory=traj)
    s = fs.scene
    misses = []
    for shift in (0.0, 2.5e-5, 5e-5):
        run = loop(s, traj, finger_mechanism(fs), t_r + shift)
        pred = predict_finger_release(s.model, s.chain, traj, g, fs.frame, s.ball.mass, t_r + shift)
        assert np.linalg.norm(run.landing_from_state - run.landing) < 1e-6  # the last loss is what flies
        assert abs(run.release.contact_loss_estimate - pred.contact_loss_time) < 5e-4
        assert np.linalg.norm(pred.landing - run.landing) < 5e-3
        misses.append(pred.landing - run.landing)
        # ball - hand at the estimated loss (the ball's free flight taken back, the hand interpolated
        # between the boundaries) is the prediction's to 20 mm/s (4.9 / 11.3 / 13.1 mm/s measured);
        # at the boundary after the loss, where the hand has braked on, it is 2-3 times as far off
        st = run.release
        at_loss = np.linalg.norm(st.velocity_difference_at_estimate - pred.velocity_difference)
        assert at_loss < 0.02 and at_loss < 0.6 * np.linalg.norm(st.velocity_difference - pred.velocity_difference)
    assert np.max(np.linalg.norm(np.asarray(misses) - misses[0], axis=1)) < 1e-4, misses


def test_the_recontact_check_agrees_with_mujoco_on_the_6r():
    """The prediction's re-contact check (the pads follow their ramp through the critically damped
    servo from rest at the loss) against MuJoCo at 1 ms on the 6R's farthest throw, mu 1: opening at
    0.15 m/s the ball clears the pads and MuJoCo's is not touched again; opening at 0.02 m/s the
    check says the trailing pad may reach it, and MuJoCo's pad does (docs/gripper.md)."""
    from simthrow.experiments.gripper_arms import prediction_rows

    fast, slow = sorted(prediction_rows(arms=("6r",), open_speeds=(0.02, 0.15), frictions=(1.0,)),
                        key=lambda r: -r["open_speed"])
    assert fast["clears_pred"] and fast["recontacts"] == 0
    assert not slow["clears_pred"] and slow["recontacts"] >= 1


@pytest.mark.parametrize("name", ["rrr", "6r"])
def test_the_compensated_finger_throw_lands_within_5_mm_of_the_plan(name):
    """validate --gripper fingers --compensate on the RRR and 6R (the RR in the test above): the
    first throw is the plan itself, the others aimed plans continued from it, and the best lands
    within 5 mm of the plan in MuJoCo (docs/gripper.md); the uncompensated fingers miss by 0.48 and
    0.66 m."""
    choice = GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE, open_speed=0.15))
    report = run(Arm.builtin(name), ThrowConfig(gripper=choice, release=ReleaseTiming(compensate=True)))
    c = report.compensation
    assert c is not None and report.landing_error < 5e-3, c["stopped"]
    target = np.asarray(c["target"])
    assert np.linalg.norm(np.asarray(report.landing) - target) == pytest.approx(report.landing_error, abs=1e-12)
    assert np.allclose(c["steps"][0]["aim_point"], target, rtol=0, atol=0)  # the first throw aims at the plan
    assert report.release_landing_errors[False] > 0.3  # the first plan, commanded at its planned instant


def test_the_aimed_release_follows_the_aim_point():
    """Compensation's retarget starts each aimed solve from the throw before: on the 6R two aim
    points 0.05 mm apart near its farthest landing give release states within 1e-3 rad and rad/s
    of each other (solved afresh from the aimer's starts, they came from local optima whose fourth
    joint differed by 6.3 rad at these two points, docs/gripper.md)."""
    from simthrow.pipeline.throw import _retarget

    arm = Arm.builtin("6r")
    config = ThrowConfig(gripper=GripperChoice("fingers", gripper("robotiq-2f85", grip_force=SQUEEZE)))
    first = plan(arm, config)
    retarget = _retarget(arm, config, first)
    aim = np.array([-1.84078, 4.73121])
    a = retarget(aim)
    b = retarget(aim + np.array([5e-5, 0.0]))
    xa = np.concatenate([a.solution.q, a.solution.qdot])
    xb = np.concatenate([b.solution.q, b.solution.qdot])
    assert np.max(np.abs(xa - xb)) < 1e-3, (xa, xb)
    assert np.linalg.norm(np.asarray(b.solution.landing) - aim - [5e-5, 0.0]) < 1e-6
