"""Solvers of the RSOP and the KTOP: one local SQP run (SLSQP with exact gradients) from a guess,
the study's procedures Opt1..Opt11 (spec section 3), and a seeded multi-start default solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from simthrow.optimize.problems import ThrowProblem

# (objective, reach constraint Eq. 13, guess strategy, population size)
PROCEDURES = {
    "opt1": ("eq11", False, "random", 1),
    "opt2": ("eq12", False, "random", 1),
    "opt3": ("eq11", True, "random", 1),
    "opt4": ("eq12", True, "random", 1),
    "opt5": ("eq12", False, "full_speed", 1),
    "opt6": ("eq12", False, "speed_signs", 1),
    "opt7": ("eq12", False, "best_of", 10),
    "opt8": ("eq12", False, "best_of", 50),
    "opt9": ("eq12", False, "best_of", 100),
    "opt10": ("eq12", False, "best_of", 300),
    "opt11": ("eq12", False, "best_of", 1000),
}
"""The study's optimisation procedures: each is one local SQP run from its initial guess."""

FEASIBILITY_TOL = 1e-9
"""Bound/constraint violation [rad, rad/s] accepted in a returned solution."""


@dataclass(frozen=True)
class LocalResult:
    """Outcome of one local solve: x (2n,), objective value f, the guess and its value, iterations."""

    x: np.ndarray
    f: float
    x_guess: np.ndarray
    f_guess: float
    iterations: int
    converged: bool


def check_procedure(name: str) -> str:
    """Normalise a procedure name ('opt9', 'Opt9', '9'); a ValueError lists the valid ones."""
    key = name.strip().lower()
    if key.isdigit():
        key = f"opt{key}"
    if key not in PROCEDURES:
        raise ValueError(f"unknown procedure {name!r}; choose from {', '.join(PROCEDURES)}")
    return key


def procedure_problem(problem: ThrowProblem, procedure: str) -> ThrowProblem:
    """The problem as a procedure poses it (its objective and whether Eq. 13 is added)."""
    objective, reach, _, _ = PROCEDURES[check_procedure(procedure)]
    return problem.variant(objective=objective, reach_constraint=reach)


def initial_guess(problem: ThrowProblem, procedure: str, rng: np.random.Generator) -> np.ndarray:
    """The initial guess (2n,) of a procedure (spec section 3); populations are ranked by Eq. 12."""
    _, _, strategy, size = PROCEDURES[check_procedure(procedure)]
    n = problem.n
    if strategy == "random":
        return problem.random_states(rng, 1)[0]
    if strategy == "full_speed":
        x = problem.random_states(rng, 1)[0]
        x[n:] = problem.limits.velocity
        return x
    if strategy == "speed_signs":
        x = problem.random_states(rng, 1)[0]
        signs = ((np.arange(2 ** n)[:, None] >> np.arange(n)) & 1) * 2.0 - 1.0
        cands = np.repeat(x[None, :], 2 ** n, axis=0)
        cands[:, n:] = signs * problem.limits.velocity
        return _best(problem, cands)
    return _best(problem, problem.random_states(rng, size))


def _best(problem: ThrowProblem, cands: np.ndarray) -> np.ndarray:
    ranked = problem.variant(objective="eq12")
    return cands[int(np.argmax(ranked.value(cands)))].copy()


def solve_local(problem: ThrowProblem, x0, *, maxiter: int = 200, ftol: float = 1e-10) -> LocalResult:
    """One SLSQP run from x0 with exact gradients; the result is clipped into the bounds."""
    x0 = np.clip(np.asarray(x0, dtype=float), problem.lower, problem.upper)

    def fun(x):
        f, g = problem.value_and_gradient_one(x)
        return -f, -g

    constraints = ()
    if problem.has_constraints:
        ccache = {}

        def cons(x):
            key = x.tobytes()
            if ccache.get("key") != key:
                ccache["key"] = key
                ccache["val"] = problem.constraints(x)
            return ccache["val"]

        constraints = ({"type": "ineq", "fun": lambda x: cons(x)[0], "jac": lambda x: cons(x)[1]},)
    res = minimize(fun, x0, jac=True, method="SLSQP", bounds=list(zip(problem.lower, problem.upper)),
                   constraints=constraints, options={"maxiter": maxiter, "ftol": ftol})
    x = np.clip(res.x, problem.lower, problem.upper)
    f = float(problem.value(x)[0])
    f0 = float(problem.value(x0)[0])
    return LocalResult(x=x, f=f, x_guess=x0, f_guess=f0, iterations=int(res.nit), converged=bool(res.success))


def run_procedure(problem: ThrowProblem, procedure: str, rng: np.random.Generator) -> LocalResult:
    """One trial of a study procedure: its guess, then one local solve of its problem variant."""
    posed = procedure_problem(problem, procedure)
    return solve_local(posed, initial_guess(posed, procedure, rng))


def solve(problem: ThrowProblem, seed: int = 0, *, population: int = 2000, starts: int = 12,
          extra_guesses=()) -> LocalResult:
    """Seeded multi-start solve aimed at the global optimum (Eq. 12 objective).

    Draws ``population`` random states, runs a local solve from each of the ``starts`` best (plus any
    ``extra_guesses``), and returns the best feasible result. The same seed gives the same answer.
    """
    rng = np.random.default_rng(seed)
    posed = problem.variant(objective="eq12")
    cands = posed.random_states(rng, population)
    values = posed.value(cands)
    order = np.argsort(-values)[:starts]
    guesses = [cands[i] for i in order] + [np.asarray(g, dtype=float) for g in extra_guesses]
    best = None
    for g in guesses:
        r = solve_local(posed, g)
        if posed.violation(r.x)[0] > FEASIBILITY_TOL:
            continue
        if best is None or r.f > best.f:
            best = r
    if best is None:  # no local solve ended feasible: report the best guess, which is feasible
        x = guesses[0]
        best = LocalResult(x=x, f=float(posed.value(x)[0]), x_guess=x, f_guess=float(posed.value(x)[0]),
                           iterations=0, converged=False)
    return best
