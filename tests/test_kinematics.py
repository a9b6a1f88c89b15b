"""Kinematics read from the compiled model agree with MuJoCo's own on random poses."""

import mujoco
import numpy as np
import pytest

from simthrow.errors import ModelError
from simthrow.model.kinematics import SerialChain
from simthrow.optimize.problems import ThrowProblem

from helpers import ARMS


def mujoco_reference(model, chain, q, qdot):
    """Site position, velocity, translational Jacobian and its time derivative from MuJoCo."""
    d = mujoco.MjData(model)
    d.qpos[chain.qpos_adr] = q
    d.qvel[chain.dof_adr] = qdot
    mujoco.mj_kinematics(model, d)
    mujoco.mj_comPos(model, d)
    mujoco.mj_comVel(model, d)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, d, jac, None, chain.site_id)
    jdot = np.zeros((3, model.nv))
    body = model.site_bodyid[chain.site_id]
    mujoco.mj_jacDot(model, d, jdot, None, d.site_xpos[chain.site_id], body)
    vel6 = np.zeros(6)
    mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_SITE, chain.site_id, vel6, 0)
    return d.site_xpos[chain.site_id].copy(), vel6[3:], jac[:, chain.dof_adr], jdot[:, chain.dof_adr]


@pytest.mark.parametrize("name", ARMS)
def test_kinematics_match_mujoco_on_random_poses(arms, name, rng):
    arm = arms[name]
    q = rng.uniform(arm.limits.q_min, arm.limits.q_max, (50, arm.n))
    qdot = rng.uniform(-arm.limits.velocity, arm.limits.velocity, (50, arm.n))
    st = arm.chain.state(q, qdot)
    p, v = arm.chain.release(q, qdot)
    for i in range(len(q)):
        pos, vel, jac, jdot = mujoco_reference(arm.model, arm.chain, q[i], qdot[i])
        np.testing.assert_allclose(st.position[i], pos, atol=1e-10, rtol=0)
        np.testing.assert_allclose(st.jacobian[i], jac, atol=1e-10, rtol=0)
        np.testing.assert_allclose(st.velocity[i], vel, atol=1e-10, rtol=0)
        np.testing.assert_allclose(v[i], vel, atol=1e-10, rtol=0)
        np.testing.assert_allclose(p[i], pos, atol=1e-10, rtol=0)
        # d(J qdot)/dq equals dJ/dt along qdot (the position Hessian is symmetric): MuJoCo's mj_jacDot.
        np.testing.assert_allclose(st.dvel_dq[i], jdot, atol=1e-10, rtol=0)


@pytest.mark.parametrize("name", ARMS)
def test_position_and_jacobian_of_poses_alone_match_mujoco(arms, name, rng):
    """SerialChain.position and .jacobian (no speeds) are the same kinematics as mj_jacSite."""
    arm = arms[name]
    q = rng.uniform(arm.limits.q_min, arm.limits.q_max, (20, arm.n))
    jac = arm.chain.jacobian(q)
    pos = arm.chain.position(q)
    assert jac.shape == (20, 3, arm.n) and pos.shape == (20, 3)
    for i in range(len(q)):
        ref_pos, _, ref_jac, _ = mujoco_reference(arm.model, arm.chain, q[i], np.zeros(arm.n))
        np.testing.assert_allclose(jac[i], ref_jac, atol=1e-10, rtol=0)
        np.testing.assert_allclose(pos[i], ref_pos, atol=1e-10, rtol=0)


@pytest.mark.parametrize("name", ARMS)
def test_velocity_derivative_matches_finite_differences(arms, name, rng):
    chain = arms[name].chain
    q = rng.uniform(-2, 2, chain.n)
    qdot = rng.uniform(-3, 3, chain.n)
    st = chain.state(q, qdot)
    h = 1e-6
    for k in range(chain.n):
        e = np.zeros(chain.n)
        e[k] = h
        fd = (chain.state(q + e, qdot).velocity - chain.state(q - e, qdot).velocity)[0] / (2 * h)
        np.testing.assert_allclose(st.dvel_dq[0][:, k], fd, atol=1e-8)


@pytest.mark.parametrize("name", ARMS)
def test_compiled_kernel_matches_vectorised_numpy(arms, name, rng):
    arm = arms[name]
    for objective in ("eq11", "eq12"):
        prob = ThrowProblem(arm.chain, arm.limits, objective=objective)
        x = prob.random_states(rng, 40)
        f, g = prob.value_and_gradient(x)
        for i in range(len(x)):
            fi, gi = prob.value_and_gradient_one(x[i])
            assert fi == pytest.approx(f[i], abs=1e-12)
            np.testing.assert_allclose(gi, g[i], atol=1e-10)


SEVEN_JOINTS = """
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <default><joint armature="0.01"/></default>
  <worldbody>
    <body name="l1" pos="0 0 0.3" quat="0.9 0.1 0.2 0.3">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <joint name="j1" axis="0 0 1" range="-3 3"/>
      <body name="l2" pos="0.1 0 0.2">
          <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <joint name="j2" axis="0 1 0" pos="0 0 0.05" range="-2 2"/>
        <joint name="j3" axis="1 0 0" range="-2 2" ref="0.3"/>
        <body name="offset" pos="0 0.05 0.3" euler="0.3 0.2 0.1">
          <body name="l4" pos="0 0 0.1">
          <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <joint name="j4" axis="0.6 0.8 0" range="-2 2"/>
            <body name="l5" pos="0 0 0.3"><inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
              <joint name="j5" axis="0 0 1" range="-2 2"/>
              <body name="l6" pos="0.1 0 0.1"><inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
                <joint name="j6" axis="0 1 0" range="-2 2"/>
                <body name="l7" pos="0 0 0.1"><joint name="j7" axis="1 0 0" range="-2 2"/>
                  <geom size="0.02"/>
                  <site name="tool" pos="0.02 0.03 0.1" euler="1 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_any_serial_hinge_chain_matches_mujoco(rng):
    """A 7-joint chain with rotated bodies, anchored hinges, two hinges in one body and a ref angle."""
    model = mujoco.MjModel.from_xml_string(SEVEN_JOINTS)
    chain = SerialChain(model, "tool")
    assert chain.n == 7 and chain.joint_names == tuple(f"j{i}" for i in range(1, 8))
    for _ in range(30):
        q = rng.uniform(-2, 2, 7)
        qdot = rng.uniform(-3, 3, 7)
        st = chain.state(q, qdot)
        pos, vel, jac, jdot = mujoco_reference(model, chain, q, qdot)
        np.testing.assert_allclose(st.position[0], pos, atol=1e-10)
        np.testing.assert_allclose(st.jacobian[0], jac, atol=1e-10)
        np.testing.assert_allclose(st.velocity[0], vel, atol=1e-10)
        np.testing.assert_allclose(st.dvel_dq[0], jdot, atol=1e-10)


def test_chain_with_a_slide_joint_is_rejected():
    xml = SEVEN_JOINTS.replace('<joint name="j5" axis="0 0 1" range="-2 2"/>',
                               '<joint name="j5" type="slide" axis="0 0 1" range="-2 2"/>')
    model = mujoco.MjModel.from_xml_string(xml)
    with pytest.raises(ModelError, match="j5.*slide.*hinge"):
        SerialChain(model, "tool")


def test_unknown_site_lists_the_sites():
    model = mujoco.MjModel.from_xml_string(SEVEN_JOINTS)
    with pytest.raises(ModelError, match="no site named 'hand'.*tool"):
        SerialChain(model, "hand")
