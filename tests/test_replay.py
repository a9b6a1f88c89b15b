"""Replaying exported files: the same landing as the simulation of the plan itself, per controller
and rate, and refusal of files for another arm."""

import json

import numpy as np
import pytest

from simthrow.cli import main
from simthrow.errors import InputError
from simthrow.export.files import export_throw, read_export, write_export
from simthrow.model.arm import Arm
from simthrow.pipeline.replay import replay
from simthrow.simulate.control import PositionControl
from simthrow.simulate.rollout import simulate

from helpers_robot import planned_throw


@pytest.fixture(scope="module")
def exported(arms, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("exports")
    out = {}
    for name, arm in (("6r", arms["6r"]), ("ur5e", Arm.builtin("ur5e"))):
        a, sol, traj = planned_throw(arm)
        out[name] = (a, sol, traj, tmp)
    return out


def _file(exported, name, rate, ext=".json"):
    arm, sol, traj, tmp = exported[name]
    path = tmp / f"{name}_{int(rate)}{ext}"
    write_export(export_throw(arm.name, arm.joint_names, traj, rate, sol.landing, sol.limits), path)
    return path


@pytest.mark.parametrize("name,rate,tol",
                         [("6r", 1000, 1e-9), ("6r", 125, 1e-9), ("ur5e", 500, 1e-4), ("ur5e", 125, 1e-4)])
def test_computed_torque_replay_lands_where_the_plan_does(exported, name, rate, tol):
    """Measured: 6R 3e-13 m at 1 kHz and 1e-10 m at 125 Hz (one cubic piece per interval is rebuilt
    exactly); UR5e 4e-5 m at 500 Hz and 5e-5 m at 125 Hz (its acceleration jumps inside intervals)."""
    arm, sol, traj, _ = exported[name]
    rep = replay(read_export(_file(exported, name, rate)), arm, "computed-torque")
    direct = simulate(arm, traj)
    assert np.linalg.norm(rep.landing - direct.landing_point) < tol
    assert rep.landing_error == pytest.approx(np.linalg.norm(rep.landing - np.asarray(sol.landing)), abs=0)


def test_position_replay_is_the_stream_the_plan_gives_the_servo(exported):
    arm, sol, traj, _ = exported["6r"]
    for ext in (".json", ".npz", ".csv", ".yaml"):
        rep = replay(read_export(_file(exported, "6r", 500, ext)), arm, "position")
        direct = simulate(arm, traj, controller=PositionControl(rate=500))
        np.testing.assert_allclose(rep.landing, direct.landing_point, rtol=0, atol=1e-9, err_msg=ext)
        assert rep.landing_error > 0.05  # a plain servo misses (see docs/robot.md)


def test_a_file_for_another_arm_or_other_joints_is_refused(exported, arms, tmp_path, capsys):
    path = _file(exported, "6r", 1000)
    with pytest.raises(InputError, match="is for arm '6r', not 'rrr'"):
        replay(read_export(path), arms["rrr"], "position")
    record = json.loads(path.read_text())
    record["joint_names"][0] = "waist"
    bad = tmp_path / "renamed.json"
    bad.write_text(json.dumps(record))
    with pytest.raises(InputError, match="do not match"):
        replay(read_export(bad), arms["6r"], "position")
    assert main(["replay", str(path), "--arm", "rrr"]) == 2
    err = capsys.readouterr().err
    assert "is for arm '6r'" in err and len(err.strip().splitlines()) == 1


def test_cli_reports_the_issue_keys(exported, capsys):
    path = _file(exported, "6r", 1000)
    assert main(["replay", str(path), "--controller", "computed-torque", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"planned_landing", "simulated", "landing_error"} <= set(out)
    assert len(out["simulated"]["landing"]) == 2 and out["landing_error"] < 1e-4
    assert main(["replay", str(path.with_suffix(".txt"))]) == 2


def test_replay_renders_the_throw_it_simulated(exported, tmp_path, capsys):
    path = _file(exported, "6r", 500)
    video = tmp_path / "replay.mp4"
    assert main(["replay", str(path), "--video", str(video), "--size", "160x120", "--fps", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert video.stat().st_size > 1000 and out["video"]["frames"] > 5
