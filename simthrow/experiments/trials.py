"""Trials of one optimisation procedure and the study's measures of a batch of them (spec section 3).

A trial is one run of a procedure (its initial guess, then one local SQP solve) with its own random
generator (see :func:`simthrow.parallel.trial_rng`). Its outcome is measured as a throw:

- distance: Dc [m] of the final release state, 0 when that state never reaches the landing plane
  (whatever objective the procedure optimised, Eq. 11 or Eq. 12);
- guess distance: the same for the initial guess;
- time: wall time [s] of the guess generation plus the local solve, measured in the worker;
- feasible: the final state satisfies every bound and constraint (within 1e-6);
- guess objective: the value at the guess of the procedure's own objective (Eq. 11 or Eq. 12, so
  negative apex heights count for Eq. 12), one reading of the study's "Average guess".
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from simthrow.optimize.problems import ThrowProblem
from simthrow.optimize.solvers import DEFAULT_LOCAL, PROCEDURES, check_procedure, run_procedure, warm_up
from simthrow.parallel import trial_rng

SUCCESS_TOLERANCE = 0.05
"""A trial succeeds when its distance is within 5 % of the best of its batch (spec section 3)."""

FEASIBLE_TOL = 1e-6
"""Largest bound/constraint violation [rad, rad/s] of a trial's result counted as feasible."""

OUTCOME_FIELDS = ("distance", "guess_distance", "time_s", "iterations", "converged", "feasible", "guess_objective")
"""Columns of the outcome array a batch of trials returns."""


def procedure_number(procedure: str) -> int:
    """1 for "opt1", ..., 11 for "opt11"."""
    return list(PROCEDURES).index(check_procedure(procedure)) + 1


def run_batch(problem: ThrowProblem, procedure: str, seed: int, stream: int, trials,
              local: str = DEFAULT_LOCAL) -> np.ndarray:
    """Trials ``trials`` (indices) of ``procedure`` on ``problem``: outcome array (len, 7).

    Columns as :data:`OUTCOME_FIELDS`. Runs in a joblib worker; the numba kernels are warmed first.
    local: the local solver ("sqp" or "slsqp").
    """
    warm_up(problem)
    throw = problem.variant(reach_constraint=False)
    out = np.empty((len(trials), len(OUTCOME_FIELDS)))
    with np.errstate(divide="ignore", invalid="ignore"):
        for row, trial in enumerate(trials):
            rng = trial_rng(seed, stream, trial)
            t0 = time.perf_counter()
            res = run_procedure(problem, procedure, rng, local=local)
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
