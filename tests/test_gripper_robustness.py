"""`robustness --gripper` and `replay --gripper`: every trial a whole MuJoCo rollout released by the
fingers or the cup. Checked against independent paths: the fingers' trial without jitter is
validate's fingers throw, a file replayed with the fingers lands where validate's fingers throw
lands, and the weld's robustness is today's to the bit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simthrow.cli import main
from simthrow.errors import InputError
from simthrow.model.arm import Arm
from simthrow.model.gripper import GripperChoice, gripper
from simthrow.pipeline import ThrowConfig, plan
from simthrow.pipeline.gripper_robustness import ScaledTrajectory, _trial_rollouts, gripper_robustness, gripper_trials

SQUEEZE = "20"
"""[N] The pads' squeeze (docs/gripper.md's RR throws): the datasheet's 235 N opens 158 ms late."""
FAST = ["--jobs", "1", "--backend", "sequential"]


def _json(argv, capsys) -> tuple:
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def rr():
    arm = Arm.builtin("rr")
    return arm, plan(arm, ThrowConfig())


def _fingers(**overrides) -> GripperChoice:
    return GripperChoice("fingers", gripper("robotiq-2f85", grip_force=float(SQUEEZE), **overrides))


def test_without_jitter_every_trial_is_validates_fingers_throw(capsys):
    """No jitter and no speed error: the trials are one deterministic rollout, and its landing is
    the one validate --gripper fingers simulates for the same plan (run by validate's own code)."""
    fingers = ["--gripper", "fingers", "--grip-force", SQUEEZE, "--gripper-latency", "0.005"]
    code, rob = _json(["robustness", "--arm", "rr", *fingers, "--trials", "4", *FAST, "--json"], capsys)
    assert code == 0
    _, val = _json(["validate", "--arm", "rr", *fingers, "--json"], capsys)
    mean = np.asarray(rob["planned_landing"]) + np.asarray(rob["mean_offset"])
    assert np.linalg.norm(mean - np.asarray(val["simulated"]["landing"])) < 1e-9
    assert rob["std_along"] < 1e-12 and rob["std_across"] < 1e-12
    g = rob["gripper"]
    assert rob["mechanism"] == "fingers" and g["rollouts"] == 1 and g["recontacted_trials"] == 0
    delay = val["release"]["contact_loss_time"] - val["release"]["command_time"]
    assert g["contact_loss_delay"]["mean"] == pytest.approx(delay, abs=1e-12) and g["contact_loss_delay"]["std"] == 0


def test_a_rollout_is_deterministic_and_takes_each_trials_latency(rr):
    """The same trial twice in one worker's scene lands at the same point to the bit (a fresh
    mechanism per rollout); another latency lands elsewhere."""
    arm, planned = rr
    traj = planned.trajectory
    t_r = float(traj.release_time)
    rows = _trial_rollouts(arm, ThrowConfig(), traj, _fingers(latency=0.005),
                           [(0.005, 1.0, t_r), (0.005, 1.0, t_r), (0.007, 1.0, t_r)])
    assert np.array_equal(rows[0].landing, rows[1].landing)
    assert rows[0].contact_loss_time == rows[1].contact_loss_time
    assert np.linalg.norm(rows[2].landing - rows[0].landing) > 1e-3


def test_the_spread_grows_with_the_fingers_jitter(capsys):
    """With a 10 ms latency (no draw clipped at 0) the same six draws scaled by 1 and 2 ms: the
    spread along and the measured contact-loss delays' spread grow with the jitter (measured
    1.45 and 2.78 cm, 2.0 and 4.0 ms)."""
    out = {}
    for jitter in ("0.001", "0.002"):
        code, out[jitter] = _json(["robustness", "--arm", "rr", "--gripper", "fingers", "--grip-force", SQUEEZE,
                                   "--gripper-latency", "0.01", "--gripper-jitter", jitter, "--trials", "6", *FAST,
                                   "--json"], capsys)
        assert code == 0 and out[jitter]["gripper"]["rollouts"] == 6
    small, large = out["0.001"], out["0.002"]
    assert 0.005 < small["std_along"] < large["std_along"]
    assert 1.5 < large["std_along"] / small["std_along"] < 2.5
    delays = [o["gripper"]["contact_loss_delay"]["std"] for o in (small, large)]
    assert 0.0 < delays[0] < delays[1]
    assert small["jitter"] == 0.001 and small["gripper"]["fingers"]["jitter"] == 0.001


def test_the_landings_are_the_same_for_any_job_count(rr):
    arm, planned = rr
    choice = _fingers(latency=0.01, jitter=0.002)
    kw = dict(trials=4, speed_error=0.01, seed=3)
    one = gripper_trials(arm, ThrowConfig(), planned.trajectory, choice, jobs=1, backend="sequential", **kw)
    two = gripper_trials(arm, ThrowConfig(), planned.trajectory, choice, jobs=2, backend="loky", **kw)
    assert np.array_equal(one.landings, two.landings) and one.rollouts == 4


def test_gripper_weld_is_todays_robustness_to_the_bit(capsys):
    """--gripper weld is the default path: the same JSON (the issue's keys, the numbers the weld gave
    before the gripper existed) and the same text."""
    base = ["robustness", "--arm", "rr", "--release-jitter", "0.002", "--trials", "30", *FAST]
    _, default = _json([*base, "--json"], capsys)
    _, weld = _json([*base, "--gripper", "weld", "--json"], capsys)
    assert weld == default
    assert set(weld) == {"trials", "planned_landing", "mean_offset", "std_along", "std_across", "ellipse95",
                         "p95_miss", "predicted_std_along"}
    assert weld["std_along"] == 0.0021934204524510534 and weld["p95_miss"] == 0.003279221603146598
    texts = []
    for extra in ([], ["--gripper", "weld"]):
        assert main([*base, *extra]) == 0
        texts.append([line for line in capsys.readouterr().out.splitlines() if not line.startswith("  time")])
    assert texts[0] == texts[1] and texts[0][0].startswith("robustness of arm 'rr': 30 throws (mujoco flights")


def test_the_cup_varies_by_the_speed_error_only(rr, capsys):
    code, out = _json(["robustness", "--arm", "rr", "--gripper", "cup", "--speed-error", "0.01", "--trials", "3",
                       *FAST, "--json"], capsys)
    assert code == 0 and out["mechanism"] == "cup" and out["jitter"] == 0.0
    assert out["gripper"]["rollouts"] == 3 and out["std_along"] > 0.01
    assert out["gripper"]["command_lead"] == 0.0 and "fingers" not in out["gripper"]
    arm, planned = rr
    with pytest.raises(InputError, match="no open command"):
        gripper_trials(arm, ThrowConfig(), planned.trajectory, GripperChoice("cup"), trials=2, compensate=True)
    with pytest.raises(InputError, match="robustness"):
        gripper_robustness(arm, ThrowConfig(), planned.trajectory, planned.solution.landing, GripperChoice("weld"))
    with pytest.raises(InputError, match="jitter"):
        gripper("robotiq-2f85", jitter=-1e-3)


def test_the_text_names_the_gripper_and_its_measured_delays(capsys):
    assert main(["robustness", "--arm", "rr", "--gripper", "fingers", "--grip-force", SQUEEZE, "--gripper-latency",
                 "0.01", "--gripper-jitter", "0.001", "--compensate", "--trials", "3", *FAST]) == 0
    out = capsys.readouterr().out
    assert "3 throws (each a MuJoCo rollout with the fingers, seed 0), fingers' latency 10 ms, jitter 1 ms" in out
    assert "ms early: the predicted delay" in out
    assert "gripper             fingers robotiq-2f85 (20 N, 0.15 m/s, mu 1); hold check passed" in out
    assert "ms after the command on average" in out and "caught again in 0 of 3 throws" in out


def test_a_scaled_trajectory_runs_the_same_path_faster(rr):
    _, planned = rr
    traj = planned.trajectory
    fast = ScaledTrajectory(traj, 1.25)
    t = np.linspace(0.0, fast.duration, 7)
    q, qd, qdd = fast.sample(t)
    q0, qd0, qdd0 = traj.sample(t * 1.25)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_allclose(qd, 1.25 * qd0, rtol=1e-15, atol=0)
    np.testing.assert_allclose(qdd, 1.5625 * qdd0, rtol=1e-15, atol=0)
    assert fast.release_time == pytest.approx(traj.release_time / 1.25, rel=1e-15)
    with pytest.raises(InputError):
        ScaledTrajectory(traj, 0.0)


def test_replay_with_the_fingers_lands_where_validate_with_the_fingers_lands(tmp_path, capsys):
    """A file of the RR's plan at 1 kHz, replayed with computed torque and the fingers: the same
    landing as validate's fingers throw of that plan (measured 1.4e-14 m), the same delay from the
    command to the contact loss, and the mechanism and the measured release in the report."""
    path = tmp_path / "rr.json"
    assert main(["plan", "--arm", "rr", "--rate", "1000", "--out", str(path)]) == 0
    capsys.readouterr()
    fingers = ["--gripper", "fingers", "--grip-force", SQUEEZE]
    code, rep = _json(["replay", str(path), *fingers, "--json"], capsys)
    assert code == 1  # the measured release misses the planned landing by 31 mm
    _, val = _json(["validate", "--arm", "rr", *fingers, "--json"], capsys)
    assert np.linalg.norm(np.asarray(rep["simulated"]["landing"]) - np.asarray(val["simulated"]["landing"])) < 1e-9
    assert rep["controller"]["name"] == "computed-torque" and rep["gripper"]["mechanism"] == "fingers"
    r, v = rep["release"], val["release"]
    assert r["mechanism"] == "fingers" and r["recontacts"] == []
    assert r["contact_loss_time"] - r["command_time"] == pytest.approx(v["contact_loss_time"] - v["command_time"],
                                                                        abs=1e-9)
    assert {c["name"]: c["passed"] for c in rep["verdict"]["checks"]}["grasp"] is True
    assert main(["replay", str(path), *fingers]) == 1
    assert "gripper             fingers robotiq-2f85: command at 0.4150 s, contact lost at 0.4290 s" in \
        capsys.readouterr().out
