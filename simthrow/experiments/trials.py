"""Trials of one optimisation procedure and the study's measures of a batch of them (spec section 3).

A trial is one run of a procedure (its initial guess, then one local SQP solve) with its own random
generator (see :func:`simthrow.parallel.trial_rng`). Its outcome is measured as a throw:

- distance: Dc [m] of the final release state, 0 when that state never reaches the landing plane
  (whatever objective the procedure optimised, Eq. 11 or Eq. 12);
- guess distance: the same for the initial guess;
- time: wall time [s] of the guess generation plus the local solve, measured in the worker;
- feasible: the final state satisfies every bound and constraint (within 1e-6);
- guess objective: the value at the guess of the procedure's own objective (Eq. 11 or Eq. 12, so
  negative apex heights count for Eq. 12), the study's "Average guess" (the default reading on the
  study arms, see docs/experiments.md; the mean guess distance is the other one).

Guesses (``guesses``) of a KTOP: "feasible" draws q uniform within its bounds and qdot uniform within
the speeds that leave room for the least displacement (:meth:`ThrowProblem.random_states`: every
guess meets Eq. 16); "uniform" draws the whole state uniform within the position and velocity
bounds, Eq. 16 met or not, as the spec defines "random" (section 3) for both problems. Both consume
the same random numbers (n positions, then n speed fractions u in [-1, 1], qdot = u times the
allowed speed), so the two draws of one trial share their positions and the signs of their speeds.
The uniform draw is the problem's RSOP twin's draw (the same bounds, no Eq. 16); the local solve is
still the KTOP's. For an RSOP both are the same draw.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from simthrow.optimize.problems import ProblemKind, ThrowProblem
from simthrow.optimize.solvers import (
    DEFAULT_LOCAL,
    PROCEDURES,
    LocalResult,
    check_local,
    check_procedure,
    initial_guess,
    procedure_problem,
    run_procedure,
    solve_local,
    warm_up,
)
from simthrow.parallel import trial_rng

SUCCESS_TOLERANCE = 0.05
"""A trial succeeds when its distance is within 5 % of the best of its batch (spec section 3)."""

FEASIBLE_TOL = 1e-6
"""Largest bound/constraint violation [rad, rad/s] of a trial's result counted as feasible."""

OUTCOME_FIELDS = ("distance", "guess_distance", "time_s", "iterations", "converged", "feasible", "guess_objective")
"""Columns of the outcome array a batch of trials returns."""


GUESSES = ("uniform", "feasible")
"""KTOP guess draws: uniform within the bounds (the spec's "random") or only states meeting Eq. 16."""


def check_guesses(guesses: str) -> str:
    """A guess draw name ("uniform" or "feasible"); a ValueError lists the valid ones."""
    if guesses not in GUESSES:
        raise ValueError(f"guesses must be one of {', '.join(GUESSES)}, got {guesses!r}")
    return guesses


AVERAGE_GUESS = ("own", "eq11")
"""Which mean a table shows as Average guess: the procedure's own objective at the guesses
(average_guess_objective) or their Eq. 11 distance (average_guess)."""


def check_average_guess(kind: str) -> str:
    """An Average guess reading ("own" or "eq11"); a ValueError lists the valid ones."""
    if kind not in AVERAGE_GUESS:
        raise ValueError(f"average_guess must be one of {', '.join(AVERAGE_GUESS)}, got {kind!r}")
    return kind


def shown_average_guess(row, kind: str) -> float:
    """The Average guess [m] of a table row under the reading ``kind``."""
    return row.average_guess_objective if check_average_guess(kind) == "own" else row.average_guess


def guess_problem(problem: ThrowProblem, guesses: str) -> ThrowProblem:
    """The problem whose random states are the guesses: the problem itself ("feasible"), or for a
    KTOP its RSOP twin with the same bounds ("uniform": uniform within them, Eq. 16 met or not)."""
    if check_guesses(guesses) == "uniform" and problem.kind is ProblemKind.KTOP:
        return problem.variant(kind=ProblemKind.RSOP)
    return problem


def run_trial(problem: ThrowProblem, procedure: str, rng: np.random.Generator, *, local: str = DEFAULT_LOCAL,
              guesses: str = "feasible") -> LocalResult:
    """One trial: :func:`run_procedure` with the guess drawn as ``guesses`` says (module docstring)."""
    drawn = guess_problem(problem, guesses)
    if drawn is problem:
        return run_procedure(problem, procedure, rng, local=local)
    posed = procedure_problem(problem, procedure)
    guess = initial_guess(procedure_problem(drawn, procedure), procedure, rng,
                          compiled=check_local(local) == "sqp")
    return solve_local(posed, guess, local=local)


def procedure_number(procedure: str) -> int:
    """1 for "opt1", ..., 11 for "opt11"."""
    return list(PROCEDURES).index(check_procedure(procedure)) + 1


def run_batch(problem: ThrowProblem, procedure: str, seed: int, stream: int, trials,
              local: str = DEFAULT_LOCAL, guesses: str = "feasible") -> np.ndarray:
    """Trials ``trials`` (indices) of ``procedure`` on ``problem``: outcome array (len, 7).

    Columns as :data:`OUTCOME_FIELDS`. Runs in a joblib worker; the numba kernels are warmed first.
    local: the local solver ("sqp" or "slsqp"); guesses: the KTOP guess draw (module docstring).
    """
    warm_up(problem)
    throw = problem.variant(reach_constraint=False)
    out = np.empty((len(trials), len(OUTCOME_FIELDS)))
    with np.errstate(divide="ignore", invalid="ignore"):
        for row, trial in enumerate(trials):
            rng = trial_rng(seed, stream, trial)
            t0 = time.perf_counter()
            res = run_trial(problem, procedure, rng, local=local, guesses=guesses)
            elapsed = time.perf_counter() - t0
            dist, guess = throw.distance(np.stack([res.x, res.x_guess]))
            feasible = throw.violation(res.x)[0] <= FEASIBLE_TOL
            out[row] = (dist, guess, elapsed, res.iterations, res.converged, feasible, res.f_guess)
    return out


@dataclass(frozen=True)
class BatchMeasures:
    """The study's measures of one batch of trials.

    best, average [m]: largest and mean distance after optimisation (infeasible results count as 0);
    average_guess [m]: mean distance of the initial guesses; success_pct: % of trials within 5 % of
    best; time_ms: mean time per optimisation [ms] (guess generation included), time_ms_median its
    median; iterations: mean SQP iterations; infeasible: number of trials ending infeasible;
    average_guess_objective: mean of each guess's value of the procedure's own objective [m] (NaN
    for outcome arrays without that column).
    """

    best: float
    average: float
    average_guess: float
    success_pct: float
    time_ms: float
    time_ms_median: float
    iterations: float
    infeasible: int
    trials: int
    average_guess_objective: float = float("nan")


def measure(outcomes: np.ndarray, tolerance: float = SUCCESS_TOLERANCE) -> BatchMeasures:
    """Measures of an outcome array (trials, 6 or 7) from :func:`run_batch`."""
    outcomes = np.asarray(outcomes, dtype=float)
    feasible = outcomes[:, 5] > 0.5
    dist = np.where(feasible, outcomes[:, 0], 0.0)
    best = float(dist.max())
    success = dist >= (1.0 - tolerance) * best if best > 0 else np.zeros(len(dist), dtype=bool)
    times = outcomes[:, 2] * 1e3
    return BatchMeasures(best=best, average=float(dist.mean()), average_guess=float(outcomes[:, 1].mean()),
                         success_pct=float(100.0 * success.mean()), time_ms=float(times.mean()),
                         time_ms_median=float(np.median(times)), iterations=float(outcomes[:, 3].mean()),
                         infeasible=int((~feasible).sum()), trials=len(dist),
                         average_guess_objective=(float(outcomes[:, 6].mean()) if outcomes.shape[1] > 6
                                                  else float("nan")))
