"""Solvers: feasibility, global optimality, the KTOP/RSOP relations, determinism, procedures."""

import numpy as np
import pytest
from scipy.optimize import differential_evolution

from simthrow.optimize.solve import optimize, problem_for
from simthrow.optimize.solvers import PROCEDURES, check_procedure, run_procedure, solve

from helpers import ARMS

SWEEP = (10, 5, 2.5, 1.5, 1.0, 0.75, 0.5)


@pytest.fixture(scope="module")
def rsop(arms):
    return {name: optimize(arms[name], "rsop", seed=0) for name in ARMS}


def test_rr_rsop_matches_an_independent_global_search(arms, rsop):
    """Differential evolution (gradient-free, population-based) over the 4 RR variables."""
    prob = problem_for(arms["rr"], "rsop")
    res = differential_evolution(lambda x: -prob.value(x)[0], list(zip(prob.lower, prob.upper)),
                                 seed=3, tol=1e-10, maxiter=3000, polish=True)
    assert rsop["rr"].distance == pytest.approx(-res.fun, rel=1e-6)


def test_rr_rsop_beats_every_grid_state(arms, rsop):
    """Dense grid over both joint angles with every vertex of the speed box (and the speed box
    interior on a coarser grid): nothing beats the solver's optimum, and the grid gets close."""
    prob = problem_for(arms["rr"], "rsop")
    q1, q2 = np.meshgrid(np.linspace(prob.lower[0], prob.upper[0], 500),
                         np.linspace(prob.lower[1], prob.upper[1], 300))
    best = -np.inf
    for s1 in np.linspace(-np.pi, np.pi, 5):
        for s2 in np.linspace(-np.pi, np.pi, 5):
            X = np.column_stack([q1.ravel(), q2.ravel(), np.full(q1.size, s1), np.full(q1.size, s2)])
            best = max(best, prob.value(X).max())
    assert best <= rsop["rr"].distance + 1e-9
    assert best >= 0.995 * rsop["rr"].distance


@pytest.mark.parametrize("name", ARMS)
def test_default_solve_is_the_same_global_optimum_for_every_seed(arms, rsop, name):
    values = [optimize(arms[name], "rsop", seed=s).distance for s in range(1, 5)]
    np.testing.assert_allclose(values, rsop[name].distance, rtol=1e-7)


def test_arms_with_more_joints_throw_at_least_as_far(rsop):
    # The 6R with its wrist locked is the RRR, so its optimum bounds the RRR's from above.
    assert rsop["6r"].distance >= rsop["rrr"].distance


@pytest.mark.parametrize("name", ARMS)
def test_same_seed_gives_the_same_answer(arms, name):
    a = optimize(arms[name], "ktop", accel=1.5, jerk=20, seed=7)
    b = optimize(arms[name], "ktop", accel=1.5, jerk=20, seed=7)
    assert a.q == b.q and a.qdot == b.qdot and a.distance == b.distance
    c = optimize(arms[name], "rsop", procedure="opt4", seed=11)
    d = optimize(arms[name], "rsop", procedure="opt4", seed=11)
    assert c.q == d.q and c.distance == d.distance


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("jerk", [None, 50.0])
def test_ktop_sweep_is_bounded_by_rsop_monotone_and_feasible(arms, rsop, name, jerk):
    arm = arms[name]
    distances = []
    for accel in SWEEP:
        sol = optimize(arm, "ktop", accel=accel, jerk=jerk, seed=0)
        prob = problem_for(arm, "ktop", accel=accel, jerk=jerk)
        x = np.concatenate([sol.q, sol.qdot])
        assert prob.violation(x)[0] <= 1e-9
        assert np.all(np.abs(sol.qdot) <= arm.limits.velocity + 1e-12)
        dq = np.array(sol.displacement)
        assert np.all(np.array(sol.q) - dq >= arm.limits.q_min - 1e-9)
        assert np.all(np.array(sol.q) + dq <= arm.limits.q_max + 1e-9)
        assert sol.flight_time > 0
        distances.append(sol.distance)
    distances = np.array(distances)
    assert np.all(distances <= rsop[name].distance * (1 + 1e-9))
    assert np.all(np.diff(distances) <= 1e-7), distances  # tighter limit: no farther throw


@pytest.mark.parametrize("name", ARMS)
def test_ktop_with_huge_acceleration_limit_equals_rsop(arms, rsop, name):
    sol = optimize(arms[name], "ktop", accel=1e6, jerk=1e9, seed=0)
    assert sol.distance == pytest.approx(rsop[name].distance, rel=1e-7)


def test_jerk_limit_never_helps(arms):
    for accel in (1.0, 2.5):
        a = optimize(arms["rrr"], "ktop", accel=accel, seed=0).distance
        b = optimize(arms["rrr"], "ktop", accel=accel, jerk=10.0, seed=0).distance
        assert b <= a + 1e-9


def test_solution_is_a_local_maximum(arms, rng):
    """No small feasible perturbation of the KTOP optimum throws farther."""
    arm = arms["6r"]
    sol = optimize(arm, "ktop", accel=1.0, seed=0)
    prob = problem_for(arm, "ktop", accel=1.0)
    x = np.concatenate([sol.q, sol.qdot])
    f = prob.value(x)[0]
    trials = np.clip(x + rng.normal(0, 1e-3, (5000, x.size)), prob.lower, prob.upper)
    feasible = prob.violation(trials) <= 0
    assert feasible.sum() > 100
    assert prob.value(trials[feasible]).max() <= f + 1e-9


def kkt_residual(prob, x, tol=1e-7):
    """Largest violation of first-order optimality of a bound-constrained maximisation at x: the
    gradient must vanish on free variables and point out of the box on active bounds."""
    _, g = prob.value_and_gradient_one(x)
    at_lo = x <= prob.lower + tol
    at_hi = x >= prob.upper - tol
    res = np.where(at_lo, np.maximum(g, 0.0), np.where(at_hi, np.maximum(-g, 0.0), np.abs(g)))
    return float(res.max())


@pytest.mark.parametrize("procedure", list(PROCEDURES))
def test_every_procedure_ends_at_a_first_order_optimum(arms, procedure):
    """Each study procedure's local solve ends at a KKT point of its problem (a solver that stopped
    early or returned its guess would leave a gradient); Eq. 11 runs that start in its flat region
    stay there with a zero gradient, which also satisfies the conditions."""
    arm = arms["rrr"]
    prob = problem_for(arm, "rsop")
    from simthrow.optimize.solvers import procedure_problem

    posed = procedure_problem(prob, procedure)
    for seed in range(3):
        r = run_procedure(prob, procedure, np.random.default_rng(seed))
        assert np.all(r.x >= prob.lower) and np.all(r.x <= prob.upper)
        assert r.f >= r.f_guess - 1e-9  # a local solve never ends worse than its guess
        if not posed.reach_constraint:  # Opt3/Opt4 add Eq. 13, whose multiplier this check ignores
            assert kkt_residual(posed, r.x) < 1e-4, (procedure, seed)


def test_eq13_procedures_end_on_valid_throws(arms):
    arm = arms["6r"]
    prob = problem_for(arm, "rsop")
    for seed in range(10):
        for proc in ("opt3", "opt4"):
            r = run_procedure(prob, proc, np.random.default_rng(seed))
            p, v = arm.chain.release(*prob.split(r.x))
            assert v[0, 2] ** 2 + 2 * 9.81 * p[0, 2] >= -1e-7


def test_opt5_and_opt6_start_at_full_speed(arms):
    from simthrow.optimize.solvers import initial_guess

    prob = problem_for(arms["rrr"], "rsop")
    g5 = initial_guess(prob, "opt5", np.random.default_rng(0))
    np.testing.assert_array_equal(g5[3:], np.pi)
    g6 = initial_guess(prob, "opt6", np.random.default_rng(0))
    np.testing.assert_array_equal(np.abs(g6[3:]), np.pi)


def test_procedure_names():
    assert check_procedure("Opt9") == "opt9" and check_procedure("11") == "opt11"
    with pytest.raises(ValueError, match="opt1, opt2"):
        check_procedure("opt12")


def test_multistart_improves_on_the_best_guess(arms):
    prob = problem_for(arms["6r"], "ktop", accel=0.75)
    r = solve(prob, seed=3)
    assert r.f > r.f_guess + 0.1  # the best random state is far from the optimum


@pytest.mark.parametrize("name", ["rrr", "6r"])
def test_rrr_and_6r_rsop_match_differential_evolution(arms, rsop, name):
    """The independent gradient-free search of the RR test, on the spatial arms (the 6R's joint 6
    and the RRR's/6R's joint 1 do not change the distance; DE searches them all the same)."""
    prob = problem_for(arms[name], "rsop")
    res = differential_evolution(lambda X: -prob.value(np.asarray(X).T), list(zip(prob.lower, prob.upper)),
                                 seed=5, tol=1e-9, maxiter=4000, popsize=20, polish=False, vectorized=True,
                                 updating="deferred")
    assert -res.fun <= rsop[name].distance * (1 + 1e-9)
    assert -res.fun == pytest.approx(rsop[name].distance, rel=1e-4)


def test_the_multistart_solve_never_returns_an_infeasible_local_result(arms, monkeypatch):
    """A local solve can end outside the KTOP constraints with a larger objective than any feasible
    point; the multi-start solve must drop it. One local solve is made to end on such a point (the
    SLSQP path, which calls solve_local per start; the compiled path's filter is tested below)."""
    import dataclasses

    from simthrow.optimize import solvers

    prob = problem_for(arms["rr"], "ktop", accel=1.0)
    honest = solvers.solve_local
    calls = []

    def one_bad(problem, x0, **kw):
        res = honest(problem, x0, **kw)
        calls.append(res)
        if len(calls) == 1:  # full speed at mid-range: far beyond the room the displacement needs
            x = np.concatenate([0.5 * (problem.lower + problem.upper)[: problem.n], problem.limits.velocity])
            assert problem.violation(x)[0] > 1e-3
            return dataclasses.replace(res, x=x, f=float(problem.value(x)[0]) + 100.0)
        return res

    monkeypatch.setattr(solvers, "solve_local", one_bad)
    best = solvers.solve(prob, seed=0, local="slsqp")
    assert len(calls) > 1
    assert prob.violation(best.x)[0] <= solvers.FEASIBILITY_TOL
    feasible = [c.f for c in calls[1:] if prob.violation(c.x)[0] <= solvers.FEASIBILITY_TOL]
    assert best.f == pytest.approx(max(feasible), rel=10 * solvers.TIE_TOL)  # ties within TIE_TOL keep the first


def test_the_compiled_multistart_drops_infeasible_results_and_keeps_the_first_of_ties(arms):
    """multistart_vacuum keeps the best feasible result; with no iterations each result is its
    (clipped) start, so a start far outside the KTOP constraints with a larger objective than the
    feasible one must be dropped, a duplicate of the best must not replace it, and with nothing
    feasible the index is -1."""
    from simthrow.optimize import _sqp, solvers

    prob = problem_for(arms["rr"], "ktop", accel=1.0).variant(objective="eq12")
    terms = prob.compiled_terms()
    good = solvers.solve(prob, seed=0).x
    # full speed anywhere: far beyond the room the displacement needs; the best of them throws further
    states = prob.random_states(np.random.default_rng(1), 2000)
    states[:, prob.n:] = np.sign(states[:, prob.n:]) * prob.limits.velocity
    bad = states[_sqp.best_of_vacuum(terms, states)]
    assert prob.violation(bad)[0] > 1e-3
    assert _sqp.evaluate_vacuum(bad, terms)[0] > _sqp.evaluate_vacuum(good, terms)[0]
    args = (prob.lower, prob.upper, 0, solvers.SQP_FTOL, solvers.SQP_XTOL, solvers.SQP_CTOL, True)
    i, x, f, _, _ = _sqp.multistart_vacuum(terms, np.array([bad, good, good]), *args, solvers.FEASIBILITY_TOL,
                                           solvers.TIE_TOL)
    assert i == 1 and np.array_equal(x, good) and f == _sqp.evaluate_vacuum(good, terms)[0]
    assert _sqp.multistart_vacuum(terms, np.array([bad]), *args, solvers.FEASIBILITY_TOL, solvers.TIE_TOL)[0] == -1


@pytest.mark.parametrize("name", ARMS)
def test_the_compiled_multistart_gives_what_the_per_start_loop_gives(arms, name):
    """One compiled call over every start returns the result of solving from each start in turn
    (solve_local) under the same rule, bit for bit: it only removes the per-start overhead."""
    from simthrow.optimize import _sqp, solvers

    prob = problem_for(arms[name], "ktop", accel=0.75, jerk=10.0).variant(objective="eq12")
    terms = prob.compiled_terms()
    starts = prob.random_states(np.random.default_rng(3), 16)
    best = None
    for x0 in starts:
        r = solvers.solve_local(prob, x0, jump_restart=True)
        if prob.violation(r.x)[0] <= solvers.FEASIBILITY_TOL and (
                best is None or r.f > best.f + solvers.TIE_TOL * max(1.0, abs(best.f))):
            best = r
    i, x, f, iterations, _ = _sqp.multistart_vacuum(
        terms, np.clip(starts, prob.lower, prob.upper), prob.lower, prob.upper, 200, solvers.SQP_FTOL,
        solvers.SQP_XTOL, solvers.SQP_CTOL, True, solvers.FEASIBILITY_TOL, solvers.TIE_TOL)
    assert best is not None and np.array_equal(x, best.x) and f == best.f and iterations == best.iterations


def test_population_values_are_the_local_solvers_values_to_the_last_bit(arms):
    """The population kernel (value only, no derivatives) ranks by exactly the values the local
    solver's kernel computes, for both objectives."""
    from simthrow.optimize import _sqp

    rng = np.random.default_rng(5)
    for name in ARMS:
        for objective in ("eq11", "eq12"):
            prob = problem_for(arms[name], "ktop", accel=1.0).variant(objective=objective)
            terms = prob.compiled_terms()
            X = prob.random_states(rng, 500)
            reference = np.array([_sqp.evaluate_vacuum(x, terms)[0] for x in X])
            assert np.array_equal(_sqp.values_vacuum(terms, X), reference)
            assert _sqp.best_of_vacuum(terms, X) == int(np.argmax(reference))


# --- the global KTOP solve: one optimum for every seed ------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("jerk", [None, 10.0])
def test_default_ktop_solve_is_the_same_optimum_for_every_seed(arms, name, jerk):
    """Every acceleration of the study's sweep, seeds 0-9: the same distance to 1e-6 (before the
    KTOP's second population, seed 0 ended 0.13 % short on the 6R at 0.5 rad/s^2, seed 8 12 % on
    the RR). The 6R's optima at low limits differ by as little as 1e-5, so this also needs the
    local solves to converge tightly."""
    for accel in SWEEP:
        prob = problem_for(arms[name], "ktop", accel=accel, jerk=jerk)
        values = np.array([prob.distance(solve(prob, seed=s).x)[0] for s in range(10)])
        assert prob.violation(np.array([solve(prob, seed=0).x]))[0] <= 1e-9
        np.testing.assert_allclose(values, values.max(), rtol=1e-6, err_msg=f"{name} accel {accel} jerk {jerk}")


# --- the compiled SQP against SLSQP ---------------------------------------------------------------
def kkt_multiplier_residual(prob, x, tol=1e-7):
    """First-order optimality of max f s.t. c(x) >= 0 and the bounds at x: the least-squares fit of
    -grad f by the gradients of the active constraints and bounds with non-negative multipliers
    (scipy's NNLS); returns the residual relative to |grad f| (0 at a KKT point)."""
    from scipy.optimize import nnls

    _, g = prob.value_and_gradient_one(x)
    c, Jc = prob.constraints(x)
    cols = [Jc[j] for j in range(len(c)) if c[j] <= tol]
    eye = np.eye(x.size)
    cols += [eye[i] for i in range(x.size) if x[i] <= prob.lower[i] + tol]
    cols += [-eye[i] for i in range(x.size) if x[i] >= prob.upper[i] - tol]
    if not cols:
        return float(np.linalg.norm(g) / max(1.0, np.linalg.norm(g)))
    _, res = nnls(np.array(cols).T, -g)
    return float(res / max(1.0, np.linalg.norm(g)))


def random_problem(arms, rng):
    """A study arm with random speed limits and, for a KTOP, random acceleration and jerk limits."""
    name = ARMS[rng.integers(len(ARMS))]
    arm = arms[name]
    qdot = arm.limits.velocity * rng.uniform(0.3, 1.0, arm.chain.n)
    if rng.uniform() < 0.3:
        return name, problem_for(arm, "rsop", velocity=qdot)
    accel = rng.uniform(0.3, 6.0, arm.chain.n)
    jerk = rng.uniform(2.0, 40.0, arm.chain.n) if rng.uniform() < 0.5 else None
    return name, problem_for(arm, "ktop", accel=accel, jerk=jerk, velocity=qdot)


def test_sqp_and_slsqp_find_the_same_optimum_on_random_problems(arms):
    """Random limits on the study arms: the multi-start solve with each local solver reaches the
    same distance, and the compiled solver's result is feasible and a KKT point."""
    rng = np.random.default_rng(2026)
    for _ in range(6):
        name, prob = random_problem(arms, rng)
        a = solve(prob, seed=1, local="sqp")
        b = solve(prob, seed=1, local="slsqp")
        assert a.f == pytest.approx(b.f, rel=1e-6), (name, prob.kind)
        assert prob.violation(a.x)[0] <= 1e-9
        assert kkt_multiplier_residual(prob.variant(objective="eq12"), a.x) < 1e-5, (name, prob.kind)


@pytest.mark.parametrize("procedure", ["opt2", "opt4", "opt9"])
def test_sqp_local_solves_end_at_kkt_points(arms, procedure):
    """From the procedures' guesses on the RSOP and a jerk-limited KTOP: every compiled local solve
    that reports convergence ends feasible at a KKT point of its problem (Eq. 13 included for
    Opt4), and most do. (From a guess below the landing plane an Eq. 13 solve can stall, as
    SLSQP's also do: on 40 such guesses both stop early in 5 to 12 %.)"""
    from simthrow.optimize.solvers import initial_guess, procedure_problem, solve_local

    for prob in (problem_for(arms["6r"], "rsop"), problem_for(arms["rrr"], "ktop", accel=1.0, jerk=20.0)):
        posed = procedure_problem(prob, procedure)
        rng = np.random.default_rng(7)
        converged = 0
        for _ in range(10):
            g = initial_guess(posed, procedure, rng)
            r = solve_local(posed, g, local="sqp")
            if posed.violation(np.clip(g, posed.lower, posed.upper))[0] == 0:
                assert r.f >= r.f_guess - 1e-9  # from a feasible guess it never ends worse
            if r.converged:
                converged += 1
                assert posed.violation(r.x)[0] <= 1e-9
                assert kkt_multiplier_residual(posed, r.x) < 1e-5
        assert converged >= 8


def test_check_local_names():
    from simthrow.errors import InputError
    from simthrow.optimize.solvers import check_local

    assert check_local("SLSQP") == "slsqp" and check_local("sqp") == "sqp"
    with pytest.raises(InputError, match="sqp, slsqp"):
        check_local("ipopt")


@pytest.mark.parametrize("name", ["ur5e", "panda"])
def test_the_rsop_optimum_bounds_the_ktop_optimum_for_the_real_arms(name):
    """The KTOP adds constraints to the RSOP, so its optimum can never be farther; and every seed finds
    the same RSOP optimum (12 uniform starts alone ended up to 0.2 m short on the UR5e)."""
    from simthrow.model.arm import Arm

    arm = Arm.builtin(name)
    rsop = [optimize(arm, "rsop", seed=s).distance for s in range(5)]
    ktop = optimize(arm, "ktop", seed=0).distance
    assert max(rsop) - min(rsop) <= 1e-9 * max(rsop)
    assert min(rsop) >= ktop - 1e-9
