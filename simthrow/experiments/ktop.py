"""The study's KTOP sweep (spec section 4): the recast trajectory problem (Eq. 16) under one
acceleration limit on every joint, for each limit of a list, optionally with a jerk limit.

Per limit: ``trials`` trials of a procedure (default Opt9, best of 100 random guesses), measured
like the RSOP table, and one local KTOP solve started from the RSOP optimum ("RSOP guess").
Trial ``t`` at the ``i``-th limit of procedure ``optK`` draws from
``default_rng([seed, 1000 (i + 1) + K, t])``.

guesses: "uniform" (the study's conditions, spec sections 3-4: random guesses uniform within the
position and velocity bounds, Eq. 16 met or not) or "feasible" (only guesses meeting Eq. 16, the
draw of :meth:`ThrowProblem.random_states`); see :mod:`simthrow.experiments.trials`. Both draws use
the same random numbers, so the two sweeps of one seed differ only in the guesses' speeds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from simthrow.experiments.trials import (
    FEASIBLE_TOL,
    BatchMeasures,
    check_average_guess,
    check_guesses,
    measure,
    procedure_number,
    run_batch,
)
from simthrow.io import jsonable
from simthrow.model.arm import Arm
from simthrow.optimize.solve import problem_for
from simthrow.optimize.solvers import DEFAULT_LOCAL, check_local, check_procedure, solve, solve_local
from simthrow.parallel import batch_size, batches, default_jobs, run_tasks

STUDY_ACCELS = (10.0, 5.0, 2.5, 1.5, 1.0, 0.75, 0.5)
"""Acceleration limits [rad/s^2] of the study's sweep, the same on every joint."""


@dataclass(frozen=True)
class SweepRow:
    """One acceleration limit of the sweep.

    accel [rad/s^2]; best, average, average_guess [m] as in the RSOP table; rsop_guess [m]: distance
    of one local KTOP solve started from the RSOP optimum (rsop_guess_feasible: whether it ended
    within the limits; if not, the distance is 0); success_pct: % of trials within 5 % of best;
    time_ms: mean time per optimisation (guess included), time_ms_median its median;
    average_guess_objective [m]: the mean Eq. 12 value at the guesses (negative apex heights included).
    """

    accel: float
    best: float
    average: float
    average_guess: float
    rsop_guess: float
    rsop_guess_feasible: bool
    success_pct: float
    time_ms: float
    time_ms_median: float
    iterations: float
    infeasible: int
    trials: int
    average_guess_objective: float = float("nan")


@dataclass(frozen=True)
class KtopSweep:
    """The KTOP sweep of one arm. jerk [rad/s^3] or None; rsop_optimum [m]: the RSOP distance;
    guesses: "uniform" or "feasible" (module docstring); average_guess_kind: which mean the table
    shows as Average guess, "own" (average_guess_objective) or "eq11" (average_guess)."""

    arm: str
    trials: int
    seed: int
    procedure: str
    jerk: float | None
    rsop_optimum: float
    jobs: int
    backend: str
    wall_time_s: float
    rows: tuple
    local: str = DEFAULT_LOCAL
    guesses: str = "feasible"
    average_guess_kind: str = "eq11"

    def to_dict(self) -> dict:
        return {"experiment": "ktop_sweep", "local": self.local, "guesses": self.guesses,
                "average_guess_kind": self.average_guess_kind, "arm": self.arm, "trials": self.trials,
                "seed": self.seed,
                "procedure": self.procedure, "jerk": self.jerk, "rsop_optimum": self.rsop_optimum,
                "jobs": self.jobs, "backend": self.backend, "wall_time_s": self.wall_time_s,
                "time_statistic": "mean over trials, per optimisation, guess generation included",
                "rows": [jsonable(r) for r in self.rows]}


def ktop_sweep(arm: Arm, *, accels=STUDY_ACCELS, jerk: float | None = None, trials: int = 1000,
               procedure: str = "opt9", velocity=None, seed: int = 0, jobs: int | None = None,
               backend: str = "loky", scheduler: str | None = None, progress: bool = False,
               local: str = DEFAULT_LOCAL, guesses: str = "feasible",
               average_guess: str = "eq11") -> KtopSweep:
    """Run the sweep on an arm, one row per acceleration limit [rad/s^2] (the same on every joint).

    jerk [rad/s^3]: optional jerk limit; velocity [rad/s]: speed limit override (default the model's).
    local: the local solver of every solve ("sqp" or "slsqp"); guesses: "uniform" or "feasible";
    average_guess: the Average guess the table shows, "own" or "eq11" (both are in every row).
    """
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    accels = [float(a) for a in accels]
    if not accels:
        raise ValueError("give at least one acceleration limit")
    procedure = check_procedure(procedure)
    local = check_local(local)
    guesses = check_guesses(guesses)
    average_guess = check_average_guess(average_guess)
    jobs = jobs or default_jobs()
    rsop = problem_for(arm, "rsop", velocity=velocity)
    x_rsop = solve(rsop, seed=seed, local=local).x
    rsop_best = float(rsop.distance(x_rsop)[0])
    problems = [problem_for(arm, "ktop", accel=a, jerk=jerk, velocity=velocity) for a in accels]
    size = batch_size(trials * len(accels), jobs)
    k = procedure_number(procedure)
    tasks = [(prob, procedure, seed, 1000 * (i + 1) + k, chunk, local, guesses)
             for i, prob in enumerate(problems) for chunk in batches(range(trials), size)]
    t0 = time.perf_counter()
    label = f"KTOP {arm.name}" + (f" (jerk {jerk:g})" if jerk else "")
    outcomes = run_tasks(run_batch, tasks, jobs=jobs, backend=backend, scheduler=scheduler,
                         progress=progress, desc=label, total=trials * len(accels))
    wall = time.perf_counter() - t0
    rows = []
    for i, (a, prob) in enumerate(zip(accels, problems)):
        parts = [o for t, o in zip(tasks, outcomes) if t[3] == 1000 * (i + 1) + k]
        m = measure(np.concatenate(parts))
        guess_dist, guess_ok = _from_rsop_optimum(prob, x_rsop, local)
        rows.append(SweepRow(accel=a, rsop_guess=guess_dist, rsop_guess_feasible=guess_ok,
                             **{f: getattr(m, f) for f in BatchMeasures.__dataclass_fields__}))
    return KtopSweep(arm=arm.name, trials=trials, seed=seed, procedure=procedure,
                     jerk=None if jerk is None else float(jerk), rsop_optimum=rsop_best, jobs=jobs,
                     backend=backend, wall_time_s=wall, rows=tuple(rows), local=local, guesses=guesses,
                     average_guess_kind=average_guess)


def _from_rsop_optimum(problem, x_rsop, local: str = DEFAULT_LOCAL) -> tuple:
    """(distance, feasible) of one local Eq. 12 KTOP solve started from the RSOP optimum."""
    with np.errstate(divide="ignore", invalid="ignore"):
        res = solve_local(problem.variant(objective="eq12"), x_rsop, local=local)
        ok = bool(problem.violation(res.x)[0] <= FEASIBLE_TOL)
        return (float(problem.distance(res.x)[0]) if ok else 0.0), ok
