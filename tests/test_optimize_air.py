"""Optimisation in air: the drag objective's exact gradient, the multi-start's global optimum in air,
and how the air optimum relates to the vacuum optimum."""

import numpy as np
import pytest
from conftest import ARMS
from scipy.optimize import differential_evolution

from simthrow.flight import VACUUM, DragFlight, ball_named
from simthrow.optimize.solve import optimize, problem_for

TENNIS = DragFlight(ball_named("tennis"))
TENNIS_SPIN = DragFlight(ball_named("tennis"), magnus=True)


def _central(prob, x, h=1e-6):
    return np.array([(prob.value(x + e)[0] - prob.value(x - e)[0]) / (2 * h) for e in np.eye(x.size) * h])


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("flight", [TENNIS, TENNIS_SPIN], ids=["drag", "drag+magnus"])
@pytest.mark.parametrize("objective", ["eq11", "eq12"])
def test_air_objective_gradient_matches_finite_differences(arms, name, flight, objective, rng):
    prob = problem_for(arms[name], "rsop", flight=flight).variant(objective=objective)
    for x in prob.random_states(rng, 6):
        f, g = prob.value_and_gradient_one(x)
        assert f == pytest.approx(prob.value(x)[0], abs=1e-12)
        np.testing.assert_allclose(g, _central(prob, x), atol=1e-6, rtol=1e-5)


def test_spin_lift_changes_the_objective_through_the_hand_rate(arms):
    """With Magnus lift the hand's angular velocity w = sum qdot_k a_k matters, and the gradient with
    respect to the joint rates carries it."""
    prob = problem_for(arms["6r"], "rsop", flight=TENNIS_SPIN)
    plain = problem_for(arms["6r"], "rsop", flight=TENNIS)
    x = optimize(arms["6r"], "rsop", flight=TENNIS).q + optimize(arms["6r"], "rsop", flight=TENNIS).qdot
    x = np.array(x)
    p, v, w = prob.release_states(x)
    assert np.linalg.norm(w) > 1.0
    assert prob.value(x)[0] != plain.value(x)[0]


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("problem", ["rsop", "ktop"])
def test_default_solve_finds_the_same_air_optimum_for_every_seed(arms, name, problem):
    kw = dict(accel=1.0) if problem == "ktop" else {}
    values = [optimize(arms[name], problem, seed=s, flight=TENNIS, **kw).distance for s in range(4)]
    np.testing.assert_allclose(values, values[0], rtol=1e-7)


def test_rr_air_optimum_matches_an_independent_global_search(arms):
    prob = problem_for(arms["rr"], "rsop", flight=TENNIS)
    best = optimize(arms["rr"], "rsop", flight=TENNIS).distance
    res = differential_evolution(lambda X: -prob.value(np.asarray(X).T), list(zip(prob.lower, prob.upper)),
                                 seed=3, tol=1e-10, maxiter=2000, polish=False, vectorized=True,
                                 updating="deferred")
    assert -res.fun <= best * (1 + 1e-9)
    assert -res.fun == pytest.approx(best, rel=1e-5)


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("ball", ["tennis", "table_tennis"])
def test_air_optimum_is_at_least_the_vacuum_optimum_flown_in_air(arms, name, ball):
    flight = DragFlight(ball_named(ball))
    vac = optimize(arms[name], "rsop")
    air = optimize(arms[name], "rsop", flight=flight)
    prob = problem_for(arms[name], "rsop", flight=flight)
    vac_in_air = prob.distance(np.array(vac.q + vac.qdot))[0]
    assert air.distance >= vac_in_air - 1e-12
    assert air.distance < vac.distance  # air only shortens a throw of these arms
    # the solution reports the flight of its own model
    p, v = np.array(air.release_position), np.array(air.release_velocity)
    np.testing.assert_allclose(air.landing, flight.landing(p, v).point, atol=1e-12)
    assert VACUUM.landing(p, v).point[0] != pytest.approx(air.landing[0], abs=1e-3)


def test_vacuum_problem_is_untouched(arms):
    """The default flight is the study's vacuum, computed by the closed-form kernels."""
    prob = problem_for(arms["6r"], "rsop")
    assert prob.flight is VACUUM and not prob.in_air
