"""The ball in a model: finding it and its grip, rejecting models that cannot throw, and adding a ball,
grip and motors to a user's arm with the MjSpec API."""

import mujoco
import numpy as np
import pytest

from simthrow.model.arm import Arm, builtin_model_path, load_spec
from simthrow.errors import ModelError
from simthrow.model.kinematics import SerialChain
from simthrow.model.scene import BALL_BODY, BALL_JOINT, GRIP, GRIP_SOLIMP, add_ball, find_ball, grip_solref

SITE = "ball_site"


def rr_spec() -> mujoco.MjSpec:
    return load_spec(builtin_model_path("rr"))


def compiled(spec: mujoco.MjSpec):
    model = spec.compile()
    return model, SerialChain(model, SITE)


def site_world_position(model, site_id):
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[site_id].copy(), data


@pytest.mark.parametrize("name", ["rr", "rrr", "6r"])
def test_shipped_arms_have_a_free_ball_welded_on_the_site(arms, name):
    arm = arms[name]
    m = arm.model
    ball = find_ball(m, arm.chain)
    assert ball.body_id == m.body(BALL_BODY).id
    assert ball.weld_id == m.equality(GRIP).id
    assert ball.joint_id == m.joint(BALL_JOINT).id
    assert ball.qpos_adr == m.jnt_qposadr[ball.joint_id] and ball.dof_adr == m.jnt_dofadr[ball.joint_id]
    assert ball.holder_id == m.site_bodyid[arm.chain.site_id]
    assert ball.mass == pytest.approx(0.1)
    # held pose of the ball centre at qpos0 is the site, and the free joint's qpos0 puts it there too
    site, data = site_world_position(m, arm.chain.site_id)
    pos, _ = ball.held_pose(data)
    np.testing.assert_allclose(pos, site, atol=1e-12)
    np.testing.assert_allclose(m.qpos0[ball.qpos_adr:ball.qpos_adr + 3], site, atol=1e-12)
    for g in ball.geom_ids:
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0


def test_held_pose_follows_the_holder_in_any_configuration(arms, rng):
    arm = arms["6r"]
    m = arm.model
    ball = find_ball(m, arm.chain)
    data = mujoco.MjData(m)
    for _ in range(5):
        q = rng.uniform(arm.limits.q_min, arm.limits.q_max)
        data.qpos[arm.chain.qpos_adr] = q
        mujoco.mj_kinematics(m, data)
        pos, quat = ball.held_pose(data)
        np.testing.assert_allclose(pos, arm.chain.position(q)[0], atol=1e-12)
        # the weld residual is zero with the ball placed there
        data.qpos[ball.qpos_adr:ball.qpos_adr + 3] = pos
        data.qpos[ball.qpos_adr + 3:ball.qpos_adr + 7] = quat
        mujoco.mj_forward(m, data)
        assert np.max(np.abs(data.efc_pos[:6])) < 1e-12


def test_model_without_ball_is_rejected_with_a_hint():
    spec = rr_spec()
    spec.delete(spec.equality(GRIP))
    spec.delete(spec.body(BALL_BODY))
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="no ball body named 'ball'.*add_ball"):
        find_ball(model, chain)


def test_ball_must_have_a_free_joint():
    spec = rr_spec()
    spec.delete(spec.key("home"))
    ball = spec.body(BALL_BODY)
    spec.delete(spec.joint(BALL_JOINT))
    ball.add_joint(name="slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="free joint"):
        find_ball(model, chain)


def test_missing_grip_is_rejected_and_lists_the_equalities():
    spec = rr_spec()
    spec.equality(GRIP).name = "hold"
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="no weld equality named 'grip'.*hold"):
        find_ball(model, chain)


def test_grip_must_be_a_weld():
    spec = rr_spec()
    spec.delete(spec.equality(GRIP))
    spec.add_equality(name=GRIP, type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_BODY,
                      name1="forearm_link", name2=BALL_BODY, data=[0, 0, -0.6] + [0] * 9)
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="connect constraint; the grip must be a weld"):
        find_ball(model, chain)


def test_grip_on_a_link_that_does_not_carry_the_site_is_rejected():
    spec = rr_spec()
    spec.equality(GRIP).name1 = "upper_arm_link"
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="does not carry the end-effector site"):
        find_ball(model, chain)


def test_ball_that_can_collide_is_rejected():
    spec = rr_spec()
    spec.geom(BALL_BODY).contype = 1
    spec.geom("floor").conaffinity = 1
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="can collide with geom 'floor'"):
        find_ball(model, chain)


def test_explicit_contact_pair_with_the_ball_is_rejected():
    spec = rr_spec()
    spec.add_pair(name="ball_floor", geomname1=BALL_BODY, geomname2="floor")
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match="contact pair 'ball_floor'"):
        find_ball(model, chain)


def test_ball_away_from_the_site_is_rejected():
    spec = rr_spec()
    spec.body(BALL_BODY).pos = [0.0, 0.0, -1.01]  # 10 mm below the site at qpos0
    model, chain = compiled(spec)
    with pytest.raises(ModelError, match=r"10\.000 mm from the end-effector site"):
        find_ball(model, chain)


def test_weld_with_the_ball_as_body1_is_inverted():
    spec = rr_spec()
    grip = spec.equality(GRIP)
    grip.name1, grip.name2 = BALL_BODY, "forearm_link"
    model, chain = compiled(spec)
    ball = find_ball(model, chain)
    assert ball.holder_id == model.body("forearm_link").id
    np.testing.assert_allclose(ball.centre_in_holder(), [0.0, 0.0, -0.6], atol=1e-12)


@pytest.mark.parametrize("ball_is_body1", [False, True])
def test_weld_anchor_away_from_the_ball_centre_is_accounted_for(ball_is_body1):
    spec = rr_spec()
    grip = spec.equality(GRIP)
    grip.data[0:3] = [0.0, 0.05, 0.1]  # the weld's anchor, on body2
    if ball_is_body1:
        grip.name1, grip.name2 = BALL_BODY, "forearm_link"
    model, chain = compiled(spec)
    ball = find_ball(model, chain)
    np.testing.assert_allclose(ball.centre_in_holder(), [0.0, 0.0, -0.6], atol=1e-12)
    data = mujoco.MjData(model)
    data.qpos[chain.qpos_adr] = [0.7, -1.2]
    mujoco.mj_kinematics(model, data)
    pos, quat = ball.held_pose(data)
    data.qpos[ball.qpos_adr:ball.qpos_adr + 3] = pos
    data.qpos[ball.qpos_adr + 3:ball.qpos_adr + 7] = quat
    mujoco.mj_forward(model, data)
    assert np.max(np.abs(data.efc_pos[:6])) < 1e-12


# --- add_ball ---------------------------------------------------------------------------------

def test_add_ball_to_a_user_arm_leaves_the_original_alone():
    ur5e = Arm.builtin("ur5e")
    nbody = ur5e.model.nbody
    spec = add_ball(ur5e.spec, "attachment_site", radius=0.04, mass=0.2)
    assert ur5e.spec.body(BALL_BODY) is None  # the original spec is untouched
    model = spec.compile()
    chain = SerialChain(model, "attachment_site")
    ball = find_ball(model, chain)
    assert model.nbody == nbody + 1
    assert model.nu == ur5e.model.nu  # every UR5e joint already has a motor
    assert ball.mass == pytest.approx(0.2)
    g = ball.geom_ids[0]
    assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE and model.geom_size[g, 0] == pytest.approx(0.04)
    assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
    assert model.jnt_type[ball.joint_id] == mujoco.mjtJoint.mjJNT_FREE
    site, _ = site_world_position(model, chain.site_id)
    np.testing.assert_allclose(model.qpos0[ball.qpos_adr:ball.qpos_adr + 3], site, atol=1e-12)
    np.testing.assert_allclose(model.eq_solref[ball.weld_id], grip_solref(model.opt.timestep))
    np.testing.assert_allclose(model.eq_solimp[ball.weld_id], GRIP_SOLIMP)
    assert model.eq_solref[ball.weld_id, 0] >= 4 * model.opt.timestep - 1e-15


def test_add_ball_adds_motors_where_missing():
    spec = rr_spec()
    spec.delete(spec.equality(GRIP))
    spec.delete(spec.body(BALL_BODY))
    spec.delete(spec.actuator("elbow_joint"))
    out = add_ball(spec, SITE)
    model = out.compile()
    assert model.nu == 2
    motor = model.actuator("elbow_joint")
    assert motor.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[motor.id, 0] == model.joint("elbow_joint").id
    assert model.actuator_gear[motor.id, 0] == 1.0 and model.actuator_gainprm[motor.id, 0] == 1.0
    assert model.actuator_biastype[motor.id] == mujoco.mjtBias.mjBIAS_NONE
    assert not model.actuator_ctrllimited[motor.id]
    find_ball(model, SerialChain(model, SITE))


def test_add_ball_keeps_an_existing_ball():
    spec = rr_spec()
    out = add_ball(spec, SITE, mass=0.5)
    model = out.compile()
    shipped = spec.compile()
    assert model.nbody == shipped.nbody and model.neq == shipped.neq
    assert model.body_mass[model.body(BALL_BODY).id] == pytest.approx(0.1)


def test_add_ball_rejects_bad_sizes_and_sites():
    spec = rr_spec()
    with pytest.raises(ModelError, match="radius"):
        add_ball(spec, SITE, radius=0.0)
    with pytest.raises(ModelError, match="mass"):
        add_ball(spec, SITE, mass=-1.0)
    with pytest.raises(ModelError, match="no site named 'hand'"):
        add_ball(spec, "hand")
