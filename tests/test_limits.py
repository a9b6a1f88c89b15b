"""Least-displacement formulas and limit validation."""

import math

import numpy as np
import pytest

from simthrow.errors import LimitError
from simthrow.model.limits import (
    Limits,
    displacement,
    displacement_and_derivative,
    max_speed_for_displacement,
    study_eq15_displacement,
)


def test_acceleration_only_is_eq14():
    assert displacement(math.pi, 10.0) == pytest.approx(math.pi**2 / 20)
    assert displacement(-2.0, 4.0) == pytest.approx(0.5)


def test_jerk_limited_branches_and_continuity():
    a, j = 10.0, 100.0
    knee = a * a / j
    for s in (knee * (1 - 1e-9), knee * (1 + 1e-9)):
        assert displacement(s, a, j) == pytest.approx(knee * math.sqrt(knee / j), rel=1e-8)
    v = math.pi
    assert displacement(v, a, j) == pytest.approx(v * v / (2 * a) + v * a / (2 * j))
    assert displacement(0.5, a, j) == pytest.approx(0.5 * math.sqrt(0.5 / j))
    # A jerk limit never shortens the path, and a huge jerk limit gives back Eq. 14.
    s = np.linspace(0.01, 4, 200)
    assert np.all(displacement(s, a, j) >= displacement(s, a))
    np.testing.assert_allclose(displacement(s, a, 1e12), displacement(s, a), rtol=0, atol=1e-10)


def test_study_eq15_omits_the_jerk_phases():
    a, j, v = 10.0, 100.0, math.pi
    assert displacement(v, a, j) - study_eq15_displacement(v, a, j) == pytest.approx(v * a / j)


@pytest.mark.parametrize("jerk", [None, 20.0])
def test_derivative_and_inverse(jerk):
    a = 1.5
    s = np.linspace(-3, 3, 301)
    s = s[np.abs(s) > 1e-3]
    dq, d = displacement_and_derivative(s, a, jerk)
    h = 1e-7
    fd = (displacement(s + h, a, jerk) - displacement(s - h, a, jerk)) / (2 * h)
    np.testing.assert_allclose(d, fd, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(max_speed_for_displacement(dq, a, jerk), np.abs(s), rtol=1e-10)


def test_limits_reject_bad_values():
    ok = dict(q_min=[-1, -1], q_max=[1, 1], velocity=3.0)
    Limits(**ok, accel=[1, 2], jerk=5)
    with pytest.raises(LimitError, match="positive"):
        Limits(**ok, accel=0.0)
    with pytest.raises(LimitError, match="positive"):
        Limits(**{**ok, "velocity": -1})
    with pytest.raises(LimitError, match="1 or 2 values"):
        Limits(**ok, accel=[1, 2, 3])
    with pytest.raises(LimitError, match="numeric"):
        Limits(**ok, accel="fast")
    with pytest.raises(LimitError, match="q_min < q_max"):
        Limits(q_min=[1, -1], q_max=[-1, 1], velocity=1)
    with pytest.raises(LimitError, match="needs an acceleration"):
        Limits(**ok, jerk=5)
    with pytest.raises(LimitError, match="finite"):
        Limits(**ok, accel=math.inf)
