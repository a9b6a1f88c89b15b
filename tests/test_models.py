"""The MJCF models: they compile cleanly, follow the spec's geometry and carry a weldable free ball."""

import math

import mujoco
import numpy as np
import pytest

from simthrow.model.arm import Arm, builtin_model_path

from helpers import ARMS

DEG = math.pi / 180


@pytest.mark.parametrize("name", ARMS)
def test_model_steps_with_noisy_controls_without_warnings(name):
    model = mujoco.MjModel.from_xml_path(str(builtin_model_path(name)))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(500):
        data.ctrl[:] = rng.normal(0, 2.0, model.nu)
        mujoco.mj_step(model, data)
    assert data.warning.number.sum() == 0
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("name", ARMS)
def test_ball_sits_on_the_site_and_nothing_collides(name):
    arm = Arm.builtin(name)
    m = arm.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ball = m.body("ball")
    np.testing.assert_allclose(d.xpos[ball.id], d.site_xpos[arm.chain.site_id], atol=1e-12)
    np.testing.assert_allclose(d.site_xpos[arm.chain.site_id], [0, 0, -1.0], atol=1e-12)  # hanging: 0.1 - 1.1
    assert m.jnt_type[m.body_jntadr[ball.id]] == mujoco.mjtJoint.mjJNT_FREE
    assert m.geom_size[m.body_geomadr[ball.id], 0] == pytest.approx(0.03)
    weld = m.equality("grip")
    assert m.eq_type[weld.id] == mujoco.mjtEq.mjEQ_WELD
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert d.ncon == 0


def test_limits_follow_the_spec(arms):
    expect = {"rr": [360, 150], "rrr": [360, 150, 150], "6r": [360, 150, 150, 360, 150, 360]}
    for name, degs in expect.items():
        lim = arms[name].limits
        np.testing.assert_allclose(lim.q_max, np.array(degs) * DEG, rtol=1e-15)
        np.testing.assert_allclose(lim.q_min, -np.array(degs) * DEG, rtol=1e-15)
        np.testing.assert_allclose(lim.velocity, math.pi, rtol=1e-15)
        assert lim.accel is None and lim.jerk is None


def test_rr_geometry_closed_form(arms):
    chain = arms["rr"].chain
    # Positive shoulder rotation swings the hanging arm toward +x: at +90 deg it points along +x.
    np.testing.assert_allclose(chain.position([math.pi / 2, 0]), [[1.1, 0, 0.1]], atol=1e-12)
    np.testing.assert_allclose(chain.position([math.pi, 0]), [[0, 0, 1.2]], atol=1e-12)
    # Elbow at +90 deg with the upper arm hanging: forearm points along +x from the elbow at z = -0.4.
    np.testing.assert_allclose(chain.position([0, math.pi / 2]), [[0.6, 0, -0.4]], atol=1e-12)
    assert arms["rr"].planar and not arms["rrr"].planar


def test_locked_joints_reduce_6r_to_rrr_to_rr(arms, rng):
    q3 = rng.uniform(-2.5, 2.5, (200, 3))
    q6 = np.zeros((200, 6))
    q6[:, :3] = q3
    np.testing.assert_allclose(arms["6r"].chain.position(q6), arms["rrr"].chain.position(q3), atol=1e-12)
    q2 = q3[:, 1:]
    q3_locked = np.column_stack([np.zeros(200), q2])
    np.testing.assert_allclose(arms["rrr"].chain.position(q3_locked), arms["rr"].chain.position(q2), atol=1e-12)


def test_6r_wrist_geometry(arms, rng):
    chain = arms["6r"].chain
    q = rng.uniform(-3, 3, (100, 6))
    p = chain.position(q)
    q_moved = q.copy()
    q_moved[:, 5] += rng.uniform(-3, 3, 100)  # joint 6 rolls about the axis through the ball
    np.testing.assert_allclose(chain.position(q_moved), p, atol=1e-12)
    # Joint 5 -> ball is 0.2 m whatever the pose (L56), elbow -> joint 5 is 0.4 m (L34).
    st = chain.state(q, np.zeros_like(q))
    np.testing.assert_allclose(np.linalg.norm(p - st.anchors[:, 4], axis=1), 0.2, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(st.anchors[:, 4] - st.anchors[:, 2], axis=1), 0.4, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(st.anchors[:, 2] - st.anchors[:, 1], axis=1), 0.5, atol=1e-12)
    np.testing.assert_allclose(st.anchors[:, 1], np.tile([0, 0, 0.1], (100, 1)), atol=1e-12)
