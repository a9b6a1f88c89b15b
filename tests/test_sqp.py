"""The compiled SQP's parts: its kernels against the numpy and original numba paths, its QP against
the KKT conditions, its displacement twin against simthrow.model.limits."""

import numpy as np
import pytest
from conftest import ARMS

from simthrow.flight import vacuum as ballistics
from simthrow.model.limits import displacement_and_derivative
from simthrow.optimize import _kernels, _sqp
from simthrow.optimize.solve import problem_for


@pytest.mark.parametrize("name", ARMS)
def test_loop_kernels_equal_the_original_kernels(arms, name, rng):
    prob = problem_for(arms[name], "rsop")
    arrays = prob.chain.arrays
    for x in prob.random_states(rng, 50):
        n = prob.n
        ref = _kernels._release_state(*arrays, x[:n], x[n:])
        new = _kernels.release_state_loops(*arrays, x)
        for a, b in zip(ref, new):
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
        for code in (11, 12):
            f0, g0 = _kernels.objective_and_gradient(*arrays, x, code, ballistics.G)
            f1, g1 = _kernels.vacuum_objective_of_state(*new, code, ballistics.G)
            assert f1 == pytest.approx(f0, rel=1e-12, abs=1e-12)
            np.testing.assert_allclose(g1, g0, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("jerk", [None, 15.0])
def test_evaluate_vacuum_equals_the_problem(arms, rng, jerk):
    """Objective, gradient, constraints and Jacobian of the kernel against ThrowProblem's numpy
    path (KTOP with the Eq. 13 constraint added)."""
    prob = problem_for(arms["6r"], "ktop", accel=rng.uniform(0.5, 3.0, 6), jerk=jerk).variant(reach_constraint=True)
    terms = prob.compiled_terms()
    for x in prob.random_states(rng, 30):
        f, g, c, J = _sqp.evaluate_vacuum(x, terms)
        f0, g0 = prob.value_and_gradient(x)
        c0, J0 = prob.constraints(x)
        assert f == pytest.approx(f0[0], rel=1e-12)
        np.testing.assert_allclose(g, g0[0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(c, c0, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(J, J0, rtol=1e-12, atol=1e-12)
    X = prob.random_states(rng, 40)
    np.testing.assert_allclose(_sqp.values_vacuum(terms, X), prob.value(X), rtol=1e-12, atol=1e-12)
    assert _sqp.constraint_violation_vacuum(terms, X[0]) == pytest.approx(max(0.0, -prob.constraints(X[0])[0].min()))


def test_displacement_twin(rng):
    qdot = rng.uniform(-4.0, 4.0, 200)
    a = rng.uniform(0.3, 5.0, 200)
    for jerk in (None, rng.uniform(1.0, 30.0, 200)):
        dq, ddq = displacement_and_derivative(qdot, a, jerk)
        for k in range(200):
            j = 1.0 if jerk is None else jerk[k]
            d1, dd1 = _sqp.displacement_one(qdot[k], a[k], j, jerk is not None)
            assert d1 == pytest.approx(dq[k], rel=1e-14) and dd1 == pytest.approx(ddq[k], rel=1e-14, abs=1e-300)


def random_qp(rng, nv, mc):
    """A strictly convex QP with a feasible point: G = A'A + I, rows C, b = C x_f - slack."""
    A = rng.normal(size=(nv, nv))
    G = A.T @ A + np.eye(nv)
    a = rng.normal(size=nv) * 3.0
    C = rng.normal(size=(mc, nv))
    xf = rng.normal(size=nv)
    b = C @ xf - rng.uniform(0.0, 1.0, mc)
    return G, a, C, b


@pytest.mark.parametrize("nv,mc", [(4, 8), (12, 36), (13, 40)])
def test_qp_solution_meets_the_kkt_conditions(rng, nv, mc):
    """Goldfarb-Idnani's result: feasible, multipliers >= 0 and zero on inactive rows, stationary
    (G x + a = C' lambda), and no feasible point of 2000 random ones has a lower objective."""
    for _ in range(20):
        G, a, C, b = random_qp(rng, nv, mc)
        x, lam, code = _sqp.qp_dual(np.linalg.inv(G), a, C, b, np.linalg.norm(C, axis=1))
        assert code == 0
        assert np.all(C @ x - b >= -1e-9)
        assert np.all(lam >= 0)
        assert np.all(lam[C @ x - b > 1e-7] == 0)
        np.testing.assert_allclose(G @ x + a, C.T @ lam, atol=1e-8)
        obj = 0.5 * x @ G @ x + a @ x
        Y = x + rng.normal(size=(2000, nv)) * 0.3
        ok = np.all(Y @ C.T - b >= 0, axis=1)
        vals = 0.5 * np.einsum("ij,jk,ik->i", Y, G, Y) + Y @ a
        assert np.all(vals[ok] >= obj - 1e-9)


def test_qp_reports_an_infeasible_problem():
    # x >= 1 and -x >= 0 (x <= 0) cannot both hold
    x, lam, code = _sqp.qp_dual(np.eye(1), np.zeros(1), np.array([[1.0], [-1.0]]), np.array([1.0, 0.0]), np.ones(2))
    assert code == 2
