"""The study's RSOP table: Best, Average, Average guess, Success and Time of Opt1..Opt11 (spec section 3).

Each procedure runs ``trials`` independent trials; trial ``t`` of procedure ``optK`` draws from
``default_rng([seed, K, t])``, so the table is the same for any number of jobs or backend (apart
from the times).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from simthrow.experiments.trials import BatchMeasures, check_average_guess, measure, procedure_number, run_batch
from simthrow.io import jsonable
from simthrow.model.arm import Arm
from simthrow.optimize.problems import ThrowProblem
from simthrow.optimize.solve import problem_for
from simthrow.optimize.solvers import DEFAULT_LOCAL, PROCEDURES, check_local, check_procedure
from simthrow.parallel import batch_size, batches, default_jobs, run_tasks

STUDY_TRIALS = 1000
"""Trials per procedure in the study."""

STUDY_RSOP_RANGE = 2.0 * np.pi
"""+-360 deg [rad] on every joint: the bounds the study's RSOP table may have used (its narrower
Table 5 ranges are titled "KTOP analysis joint bounds"); ``bounds="study"`` applies them."""

BOUNDS = ("model", "study")


def study_bounds(problem: ThrowProblem) -> ThrowProblem:
    """The problem with +-360 deg on every joint (the speed limits unchanged)."""
    ones = np.ones(problem.n)
    return problem.variant(limits=problem.limits.with_(q_min=-STUDY_RSOP_RANGE * ones,
                                                       q_max=STUDY_RSOP_RANGE * ones))


@dataclass(frozen=True)
class ProcedureRow:
    """One row of the RSOP table; distances [m], times [ms] (mean over trials, measured in the worker).
    average_guess_objective [m]: the mean at the guesses of the procedure's own objective (Eq. 11 or
    Eq. 12, negative apex heights included) next to average_guess, the mean Eq. 11 distance."""

    procedure: str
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

    @classmethod
    def from_measures(cls, procedure: str, m: BatchMeasures) -> ProcedureRow:
        return cls(procedure=procedure, **{k: getattr(m, k) for k in BatchMeasures.__dataclass_fields__})


@dataclass(frozen=True)
class RsopTable:
    """The RSOP table of one arm. wall_time_s: elapsed time of the whole table [s] with ``jobs`` workers;
    bounds: "model" or "study"; average_guess_kind: the mean the table shows as Average guess, "own"
    (average_guess_objective) or "eq11" (average_guess); every row holds both."""

    arm: str
    trials: int
    seed: int
    jobs: int
    backend: str
    wall_time_s: float
    rows: tuple
    local: str = DEFAULT_LOCAL
    bounds: str = "model"
    average_guess_kind: str = "eq11"

    def row(self, procedure: str) -> ProcedureRow:
        key = check_procedure(procedure)
        for r in self.rows:
            if r.procedure == key:
                return r
        raise KeyError(f"procedure {procedure!r} is not in this table")

    def to_dict(self) -> dict:
        return {"experiment": "rsop_table", "arm": self.arm, "trials": self.trials, "seed": self.seed,
                "jobs": self.jobs, "backend": self.backend, "wall_time_s": self.wall_time_s,
                "local": self.local, "bounds": self.bounds, "average_guess_kind": self.average_guess_kind,
                "time_statistic": "mean over trials, per optimisation, guess generation included",
                "rows": [jsonable(r) for r in self.rows]}


def rsop_table(arm: Arm | ThrowProblem, *, trials: int = STUDY_TRIALS, procedures=None, seed: int = 0,
               jobs: int | None = None, backend: str = "loky", scheduler: str | None = None,
               progress: bool = False, name: str | None = None, local: str = DEFAULT_LOCAL,
               bounds: str = "model", average_guess: str = "eq11") -> RsopTable:
    """Run ``trials`` trials of each procedure (default all of Opt1..Opt11) on an arm's RSOP.

    arm: an :class:`Arm` (its RSOP with the model's limits) or a ready RSOP :class:`ThrowProblem`.
    jobs: worker processes (default: all CPUs). progress: tqdm bar on stderr. local: the local
    solver, "sqp" (compiled) or "slsqp" (scipy's, which the documented tables were first made with).
    bounds: "model" (the problem's joint ranges) or "study" (+-360 deg on every joint).
    average_guess: the Average guess the table shows, "own" or "eq11" (both are in every row).
    """
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    problem = problem_for(arm, "rsop") if isinstance(arm, Arm) else arm
    name = name or (arm.name if isinstance(arm, Arm) else "arm")
    if bounds not in BOUNDS:
        raise ValueError(f"bounds must be one of {', '.join(BOUNDS)}, got {bounds!r}")
    if bounds == "study":
        problem = study_bounds(problem)
    average_guess = check_average_guess(average_guess)
    procs = [check_procedure(p) for p in (procedures or PROCEDURES)]
    local = check_local(local)
    jobs = jobs or default_jobs()
    size = batch_size(trials * len(procs), jobs)
    tasks = [(problem, p, seed, procedure_number(p), chunk, local)
             for p in procs for chunk in batches(range(trials), size)]
    t0 = time.perf_counter()
    outcomes = run_tasks(run_batch, tasks, jobs=jobs, backend=backend, scheduler=scheduler,
                         progress=progress, desc=f"RSOP {name}", total=trials * len(procs))
    wall = time.perf_counter() - t0
    rows = []
    for p in procs:
        parts = [o for t, o in zip(tasks, outcomes) if t[1] == p]
        rows.append(ProcedureRow.from_measures(p, measure(np.concatenate(parts))))
    return RsopTable(arm=name, trials=trials, seed=seed, jobs=jobs, backend=backend, wall_time_s=wall,
                     rows=tuple(rows), local=local, bounds=bounds, average_guess_kind=average_guess)
