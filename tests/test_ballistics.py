"""Ballistic models against closed-form cases, each other, and finite differences."""

import math

import numpy as np
import pytest

from simthrow.flight import vacuum as B

G = B.G


def test_45_degree_launch_from_the_origin_reaches_v_squared_over_g():
    v = 5.0
    vel = np.array([v / math.sqrt(2), 0, v / math.sqrt(2)])
    assert B.distance([0, 0, 0], vel) == pytest.approx(v * v / G, rel=1e-14)
    assert B.simple_distance(vel) == pytest.approx(v * v / G, rel=1e-14)
    assert B.distance_planar([0, 0, 0], vel) == pytest.approx(v * v / G, rel=1e-14)


def test_horizontal_launch_from_height():
    h, vx = 1.3, 2.5
    assert B.distance([0.2, 0, h], [vx, 0, 0]) == pytest.approx(0.2 + vx * math.sqrt(2 * h / G), rel=1e-14)
    assert B.flight_time([0, 0, h], [vx, 0, 0]) == pytest.approx(math.sqrt(2 * h / G), rel=1e-14)


def test_landing_point_is_on_the_plane_and_on_the_parabola(rng):
    p = rng.uniform(-1, 1, (100, 3))
    v = rng.uniform(-5, 5, (100, 3))
    tau = B.flight_time(p, v)
    # The spec's valid region is vz^2 + 2 g z0 >= 0; below the plane and moving down (z0 < 0, vz < 0)
    # its formula gives the past crossing (tau < 0): such a state never lands.
    below_and_falling = (p[:, 2] < 0) & (v[:, 2] < 0)
    ok = (B.reach_discriminant(p, v) >= 0) & ~below_and_falling
    assert np.all(tau[(B.reach_discriminant(p, v) >= 0) & below_and_falling] < 0)
    z_land = p[:, 2] + v[:, 2] * tau - 0.5 * G * tau**2
    np.testing.assert_allclose(z_land[ok], 0, atol=1e-12)
    assert np.all(tau[ok] >= 0)
    np.testing.assert_allclose(B.landing_point(p, v)[ok], (p[:, :2] + v[:, :2] * tau[:, None])[ok], atol=1e-14)
    assert np.all(np.isnan(B.distance(p, v)[B.reach_discriminant(p, v) < 0]))


def test_planar_equals_spatial_in_the_xz_plane(rng):
    p = rng.uniform(-1, 1, (50, 3))
    v = rng.uniform(0, 5, (50, 3))
    p[:, 1] = v[:, 1] = 0
    np.testing.assert_allclose(B.distance_planar(p, v), B.distance(p, v), rtol=1e-14)


def test_complete_model_tends_to_simple_model_at_the_origin():
    vel = np.array([3.0, 0.0, 2.0])
    assert B.distance([0, 0, 1e-12], vel) == pytest.approx(B.simple_distance(vel), rel=1e-9)


def test_objectives_agree_where_the_throw_is_valid_and_differ_where_not(rng):
    p = rng.uniform(-1.5, 1, (400, 3))
    v = rng.uniform(-4, 4, (400, 3))
    ok = B.reach_discriminant(p, v) >= 0
    assert ok.any() and (~ok).any()
    f11 = B.objective(p, v, "eq11")[0]
    f12 = B.objective(p, v, "eq12")[0]
    np.testing.assert_allclose(f11[ok], B.distance(p, v)[ok], rtol=1e-14)
    np.testing.assert_allclose(f12[ok], f11[ok], rtol=1e-14)
    assert np.all(f11[~ok] == 0)
    assert np.all(f12[~ok] < 0)  # apex height below the plane
    np.testing.assert_allclose(f12[~ok], (p[:, 2] + v[:, 2] ** 2 / (2 * G))[~ok], rtol=1e-14)


@pytest.mark.parametrize("kind", ["eq11", "eq12"])
def test_objective_gradients_match_finite_differences(kind, rng):
    h = 1e-6
    checked = {True: 0, False: 0}
    for _ in range(200):
        p = rng.uniform(-1.5, 1, 3)
        v = rng.uniform(-4, 4, 3)
        disc = B.reach_discriminant(p, v)
        if abs(disc) < 0.5:  # away from the kink at the reach boundary
            continue
        f, gp, gv = B.objective(p, v, kind)
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            fd_p = (B.objective(p + e, v, kind)[0] - B.objective(p - e, v, kind)[0]) / (2 * h)
            fd_v = (B.objective(p, v + e, kind)[0] - B.objective(p, v - e, kind)[0]) / (2 * h)
            assert gp[k] == pytest.approx(fd_p, abs=1e-6)
            assert gv[k] == pytest.approx(fd_v, abs=1e-6)
        checked[bool(disc > 0)] += 1
    assert checked[True] > 20 and checked[False] > 20


def test_reach_constraint_and_gradient():
    p = np.array([0.3, -0.2, -0.5])
    v = np.array([1.0, 2.0, 2.0])
    c, gp, gv = B.reach_constraint(p, v)
    assert c == pytest.approx(4 - 2 * G * 0.5)
    np.testing.assert_allclose(gp, [0, 0, 2 * G])
    np.testing.assert_allclose(gv, [0, 0, 4.0])


def test_unknown_objective_is_rejected():
    with pytest.raises(ValueError, match="eq11"):
        B.objective([0, 0, 0], [1, 0, 1], "eq13")
