"""Design studies: MjSpec-edited arms with the requested link lengths, the RR and 6R studies, and the
``simthrow design`` commands."""

import json
import math

import mujoco
import numpy as np
import pytest

from simthrow.cli import main
from simthrow.experiments.design import (
    ktop_distance,
    rr_arm,
    rr_design,
    rr_workspace,
    sixr_arm,
    sixr_design,
    sixr_feasible,
)
from simthrow.model.scene import build_scene

SHOULDER = 0.1


def _ball_on_site(arm):
    model = build_scene(arm).model  # the design's throwing scene puts the ball on the moved site
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.body("ball").xpos, data.site("ball_site").xpos, atol=1e-12)


@pytest.mark.parametrize("l1", [0.0, 0.3, 0.5, 1.0])
def test_rr_arm_has_the_requested_lengths(l1):
    arm = rr_arm(l1)
    pos = arm.chain.position
    np.testing.assert_allclose(pos([0, 0])[0], [0, 0, SHOULDER - 1.0], atol=1e-12)
    np.testing.assert_allclose(pos([math.pi / 2, 0])[0], [1.0, 0, SHOULDER], atol=1e-12)
    # Bending the elbow only swings the forearm: the tip goes to x = L2 at the elbow's height.
    np.testing.assert_allclose(pos([0, math.pi / 2])[0], [1.0 - l1, 0, SHOULDER - l1], atol=1e-12)
    _ball_on_site(arm)


def test_zero_length_links_become_spheres_at_the_joint():
    for l1, geom in ((0.0, "upper_arm"), (1.0, "forearm")):
        arm = rr_arm(l1)
        assert arm.model.geom(geom).type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert rr_arm(0.4).model.geom("upper_arm").type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE


def test_sixr_arm_has_the_requested_groups():
    l2, l34, l56 = 0.2, 0.35, 0.45
    arm = sixr_arm(l2, l34, l56)
    pos = arm.chain.position
    np.testing.assert_allclose(pos(np.zeros(6))[0], [0, 0, SHOULDER - 1.0], atol=1e-12)
    elbow = np.array([0, 0, math.pi / 2, 0, 0, 0])
    np.testing.assert_allclose(pos(elbow)[0], [l34 + l56, 0, SHOULDER - l2], atol=1e-12)
    wrist = np.array([0, 0, 0, 0, math.pi / 2, 0])
    np.testing.assert_allclose(pos(wrist)[0], [l56, 0, SHOULDER - l2 - l34], atol=1e-12)
    # Joint 4 sits 3/4 along L34, as in the shipped model (0.3 of 0.4).
    np.testing.assert_allclose(arm.chain.state(np.zeros(6), np.zeros(6)).anchors[0, 3],
                               [0, 0, SHOULDER - l2 - 0.75 * l34], atol=1e-12)
    _ball_on_site(arm)


def test_workspace_is_eq21():
    np.testing.assert_allclose(rr_workspace([0.0, 0.5, 1.0]), [0.0, math.pi, 0.0], atol=1e-12)
    assert rr_workspace(0.25) == pytest.approx(math.pi * (1 - 0.25))


def test_sixr_constraints():
    assert sixr_feasible(1 / 3, 1 / 3)
    assert sixr_feasible(0.4, 0.5) and sixr_feasible(0.1, 0.4)
    assert not sixr_feasible(0.55, 0.3)   # L34 longer than the other two together
    assert not sixr_feasible(0.05, 0.5)   # L34 too short
    assert not sixr_feasible(0.45, 0.5)   # L2 = 0.05 too short


def test_bad_lengths_are_rejected():
    with pytest.raises(ValueError, match="0 <= L1 <= L"):
        rr_arm(-0.1)
    with pytest.raises(ValueError, match="0 <= L1 <= L"):
        rr_arm(1.2)
    with pytest.raises(ValueError, match="finite and >= 0"):
        sixr_arm(0.5, math.nan, 0.2)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        rr_design(weights=(0.5, 2.0))


def test_rr_design_optima_respect_the_bounds_and_the_objective():
    d = rr_design(weights=(0.0, 0.5, 1.0), points=9, jobs=2)
    by_a = {o.A: o for o in d.optima}
    for o in d.optima:
        assert 0.0 <= o.L1 <= d.total
        assert o.f >= max(d.curves[o.A]) - 1e-9        # the refined optimum is no worse than the grid
    assert by_a[1.0].L1 == pytest.approx(0.5, abs=1e-3)  # A = 1: workspace only, largest at L1 = L/2
    assert by_a[0.0].distance == pytest.approx(d.distance_max)
    assert by_a[0.0].f == pytest.approx(1.0) and by_a[1.0].f == pytest.approx(1.0, abs=1e-6)
    assert max(d.distance) <= d.distance_max + 1e-12


def test_sixr_design_optimum_respects_the_constraints():
    d = sixr_design(step=0.1, jobs=2)
    o = d.optimum
    assert o.L2 + o.L34 + o.L56 == pytest.approx(1.0, abs=1e-12)
    for length in (o.L2, o.L34, o.L56):
        assert 0.1 - 1e-9 <= length <= 0.5 + 1e-9
    assert o.distance >= d.start.distance and o.distance >= d.grid_best.distance - 1e-6
    for i, l56 in enumerate(d.l56):
        for j, l34 in enumerate(d.l34):
            assert (d.distance[i][j] is not None) == bool(sixr_feasible(l34, l56))
    # The grid is indexed [L56][L34]: an asymmetric design point solved on its own gives its value,
    # and its mirror (L34 and L56 swapped) a different one.
    i, j = d.l56.index(min(d.l56, key=lambda v: abs(v - 0.2))), d.l34.index(min(d.l34, key=lambda v: abs(v - 0.4)))
    l34, l56 = d.l34[j], d.l56[i]
    assert l34 != l56
    alone = ktop_distance(sixr_arm(1.0 - l34 - l56, l34, l56))
    mirror = ktop_distance(sixr_arm(1.0 - l34 - l56, l56, l34))
    assert d.distance[i][j] == pytest.approx(alone, rel=1e-9)
    assert abs(alone - mirror) > 1e-3


def test_design_rr_json(capsys):
    assert main(["design", "rr", "--weights", "0,1", "--points", "5", "--jobs", "1", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert [o["A"] for o in obj["optima"]] == [0.0, 1.0]
    assert set(obj["optima"][0]) >= {"A", "L1", "f"}


def test_design_6r_writes_outputs(tmp_path, capsys):
    assert main(["design", "6r", "--step", "0.2", "--jobs", "1", "--out", str(tmp_path)]) == 0
    assert "optimum (SLSQP)" in capsys.readouterr().out
    for name in ("design_6r.json", "design_6r.csv", "design_6r.md", "design_6r.png", "design_6r_grid.csv"):
        assert (tmp_path / name).is_file()


@pytest.mark.parametrize("argv, message", [
    (["design", "rr", "--weights", "0,1.5"], "[0, 1]"),
    (["design", "rr", "--weights", "a"], "not a number"),
    (["design", "rr", "--points", "2"], ">= 3"),
    (["design", "6r", "--step", "0"], "positive"),
    (["design", "6r", "--step", "0.3"], "[0.005, 0.2]"),
    (["design", "6r", "--accel", "-1"], "positive"),
    (["design", "7r"], "invalid choice"),
])
def test_bad_input_is_one_line_and_exit_code_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
