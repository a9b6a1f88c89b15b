"""Entry point of the optimisation layer: an arm and limits in, a :class:`ThrowSolution` out."""

from __future__ import annotations

import time

import numpy as np

from simthrow.flight import vacuum as ballistics
from simthrow.model.arm import Arm
from simthrow.errors import InfeasibleError
from simthrow.model.limits import Limits
from simthrow.optimize.problems import ThrowProblem
from simthrow.optimize.solution import ThrowSolution
from simthrow.optimize.solvers import DEFAULT_LOCAL, LocalResult, check_procedure, run_procedure, solve


def problem_for(arm: Arm, problem: str = "rsop", accel=None, jerk=None, qdot_max=None) -> ThrowProblem:
    """The RSOP or KTOP of an arm. accel/jerk/qdot_max: scalar or per-joint overrides of the model's
    limits (None keeps the model's; the KTOP needs an acceleration limit from one or the other)."""
    lim = arm.limits
    lim = Limits(q_min=lim.q_min, q_max=lim.q_max,
                 qdot_max=lim.qdot_max if qdot_max is None else qdot_max,
                 accel=(lim.accel if accel is None else accel) if problem == "ktop" else None,
                 jerk=(lim.jerk if jerk is None else jerk) if problem == "ktop" else None)
    return ThrowProblem(arm.chain, lim, kind=problem)


def solution_from(arm: Arm, prob: ThrowProblem, result: LocalResult, *, procedure: str, seed,
                  solve_time: float, require_valid: bool = True) -> ThrowSolution:
    """Package a local result as a ThrowSolution (distance from the spatial Dc).

    A state that never lands (one trial of a study procedure can end there) raises InfeasibleError
    when ``require_valid``, else is returned with valid=False, distance 0 and no landing point.
    """
    q, qdot = prob.split(result.x)
    p, v = arm.chain.release(q, qdot)
    p, v = p[0], v[0]
    # The spec's formula is defined where vz^2 + 2 g z0 >= 0; a release below the plane moving down
    # also has a (past) crossing, tau < 0: neither lands.
    valid = bool(ballistics.reach_discriminant(p, v) >= 0 and ballistics.flight_time(p, v) >= 0)
    if not valid and require_valid:
        raise InfeasibleError(f"no release state of arm {arm.name!r} within these limits reaches the landing plane")
    lim = prob.limits
    ktop = prob.kind == "ktop"
    return ThrowSolution(
        arm=arm.name, problem=prob.kind,
        distance=float(ballistics.distance(p, v)) if valid else 0.0, valid=valid,
        q=tuple(q), qdot=tuple(qdot), release_position=tuple(p), release_velocity=tuple(v),
        landing=tuple(ballistics.landing_point(p, v)) if valid else None,
        flight_time=float(ballistics.flight_time(p, v)) if valid else None,
        joint_names=arm.joint_names, q_min=tuple(lim.q_min), q_max=tuple(lim.q_max),
        qdot_max=tuple(lim.qdot_max),
        accel=tuple(lim.accel) if ktop else None,
        jerk=tuple(lim.jerk) if ktop and lim.jerk is not None else None,
        displacement=tuple(prob.displacement(qdot)) if ktop else None,
        procedure=procedure, seed=seed, iterations=result.iterations, solve_time=solve_time)


def optimize(arm: Arm, problem: str = "rsop", *, accel=None, jerk=None, qdot_max=None, seed: int = 0,
             procedure: str | None = None, extra_guesses=(), local: str = DEFAULT_LOCAL) -> ThrowSolution:
    """Farthest throw of an arm: the RSOP (Eq. 8) or the KTOP (Eq. 16) under accel [rad/s^2] and
    optionally jerk [rad/s^3] limits.

    procedure None runs the seeded multi-start solve (global optimum); "opt1".."opt11" runs one trial
    of that study procedure from the seed's guess. local: the local solver, "sqp" (compiled) or
    "slsqp" (scipy's, the reference).
    """
    prob = problem_for(arm, problem, accel, jerk, qdot_max)
    t0 = time.perf_counter()
    if procedure is None:
        result = solve(prob, seed=seed, extra_guesses=extra_guesses, local=local)
        name = "multistart"
    else:
        name = check_procedure(procedure)
        result = run_procedure(prob, name, np.random.default_rng(seed), local=local)
    return solution_from(arm, prob, result, procedure=name, seed=seed, solve_time=time.perf_counter() - t0,
                         require_valid=procedure is None)
