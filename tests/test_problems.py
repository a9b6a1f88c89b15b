"""RSOP/KTOP problem definitions: gradients, constraints, guesses."""

import numpy as np
import pytest

from simthrow.errors import LimitError
from simthrow.optimize.problems import ThrowProblem
from simthrow.optimize.solve import problem_for

from helpers import ARMS


def fd_gradient(fun, x, h=1e-6):
    g = np.zeros_like(x)
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = h
        g[k] = (fun(x + e) - fun(x - e)) / (2 * h)
    return g


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("objective", ["eq11", "eq12"])
def test_objective_gradient_matches_finite_differences(arms, name, objective, rng):
    arm = arms[name]
    prob = ThrowProblem(arm.chain, arm.limits, objective=objective)
    X = prob.random_states(rng, 60)
    p, v = arm.chain.release(*prob.split(X))
    disc = v[:, 2] ** 2 + 2 * 9.81 * p[:, 2]
    X = X[np.abs(disc) > 1.0][:10]  # away from the reach boundary, where Eq. 11/12 have a kink
    assert len(X) >= 5
    for x in X:
        _, g = prob.value_and_gradient_one(x)
        fd = fd_gradient(lambda y: prob.value(y)[0], x)
        np.testing.assert_allclose(g, fd, atol=1e-6)


@pytest.mark.parametrize("jerk", [None, 30.0])
def test_ktop_constraint_jacobian_matches_finite_differences(arms, jerk, rng):
    arm = arms["6r"]
    prob = problem_for(arm, "ktop", accel=2.0, jerk=jerk).variant(reach_constraint=True)
    for x in prob.random_states(rng, 5):
        c, J = prob.constraints(x)
        assert c.shape == (2 * arm.n + 1,) and J.shape == (2 * arm.n + 1, 2 * arm.n)
        for i in range(len(c)):
            np.testing.assert_allclose(J[i], fd_gradient(lambda y: prob.constraints(y)[0][i], x), atol=1e-6)


@pytest.mark.parametrize("jerk", [None, 5.0])
def test_ktop_random_guesses_are_feasible_and_fill_the_bounds(arms, jerk, rng):
    arm = arms["rrr"]
    prob = problem_for(arm, "ktop", accel=0.75, jerk=jerk)
    X = prob.random_states(rng, 2000)
    assert np.all(prob.violation(X) <= 1e-12)
    q, qdot = prob.split(X)
    assert np.all(np.abs(qdot) <= arm.limits.velocity)
    assert q.min(axis=0) == pytest.approx(arm.limits.q_min, abs=0.05)
    assert q.max(axis=0) == pytest.approx(arm.limits.q_max, abs=0.05)


def test_rsop_random_guesses_are_uniform_within_the_bounds(arms, rng):
    arm = arms["rr"]
    prob = problem_for(arm, "rsop")
    X = prob.random_states(rng, 20000)
    assert np.all((X >= prob.lower) & (X <= prob.upper))
    np.testing.assert_allclose(X.mean(axis=0), (prob.lower + prob.upper) / 2, atol=0.1)


def test_violation_measures_each_constraint(arms):
    arm = arms["rr"]
    prob = problem_for(arm, "ktop", accel=1.0)
    x = np.array([arm.limits.q_max[0] - 0.1, 0.0, 1.0, 0.0])  # needs 0.5 rad of room, has 0.1
    assert prob.violation(x)[0] == pytest.approx(0.4)
    x_ok = np.array([0.0, 0.0, 1.0, 0.0])
    assert prob.violation(x_ok)[0] == 0.0


def test_ktop_without_acceleration_limit_is_rejected(arms):
    with pytest.raises(LimitError, match="acceleration"):
        problem_for(arms["rr"], "ktop")
