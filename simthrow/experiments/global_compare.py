"""Past the study: its best-of-N strategy against global optimisers on the RSOP.

Strategies, each repeated ``repeats`` times with independent random numbers:

- ``best_of_N``: N independent trials of a study procedure (default Opt9, best of 100 random
  guesses then one SQP run), keeping the farthest; N = 1 is the procedure alone;
- ``multistart``: simthrow's default solve (:func:`simthrow.optimize.solvers.solve`: 2000 random states,
  SQP from the 12 best);
- ``differential_evolution``: scipy's ``differential_evolution`` with its default settings
  (population 15 per variable, L-BFGS-B polish) on the Eq. 12 objective, vectorised over the
  population.

Measures per strategy: success (% of repetitions within 5 % of the best distance any strategy
found, as in the study), optimum hit rate (% within 0.1 %), mean distance, mean time per repetition.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution

from simthrow.experiments.trials import FEASIBLE_TOL, SUCCESS_TOLERANCE, procedure_number, warm_up
from simthrow.io import jsonable
from simthrow.model.arm import Arm
from simthrow.optimize.problems import ThrowProblem
from simthrow.optimize.solve import problem_for
from simthrow.optimize.solvers import DEFAULT_LOCAL, check_local, check_procedure, run_procedure, solve
from simthrow.parallel import batches, default_jobs, run_tasks, trial_rng

HIT_TOLERANCE = 1e-3
"""A repetition hits the optimum when within 0.1 % of the best distance found."""

DEFAULT_BEST_OF = (1, 3, 10, 30)
"""N of the best-of-N strategies compared by default."""


def _seed_int(seed: int, stream: int, rep: int) -> int:
    return int(np.random.SeedSequence([seed, stream, rep]).generate_state(1)[0])


def _run_strategy(problem: ThrowProblem, strategy: str, size: int, procedure: str, seed: int,
                  stream: int, reps, local: str = DEFAULT_LOCAL) -> np.ndarray:
    """Repetitions ``reps`` of one strategy: array (len, 2) of distance [m] and time [s]."""
    warm_up(problem)
    throw = problem.variant(reach_constraint=False)
    posed = problem.variant(objective="eq12")
    bounds = list(zip(problem.lower, problem.upper))
    out = np.empty((len(reps), 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        for row, rep in enumerate(reps):
            t0 = time.perf_counter()
            if strategy == "best_of":
                rng = trial_rng(seed, stream, rep)
                results = [run_procedure(problem, procedure, rng, local=local).x for _ in range(size)]
                x = results[int(np.argmax(throw.distance(np.stack(results))))]
            elif strategy == "multistart":
                x = solve(problem, seed=_seed_int(seed, stream, rep), local=local).x
            elif strategy == "differential_evolution":
                res = differential_evolution(lambda xs: -posed.value(xs.T), bounds, vectorized=True,
                                             updating="deferred", seed=trial_rng(seed, stream, rep))
                x = np.clip(res.x, problem.lower, problem.upper)
            else:
                raise ValueError(f"unknown strategy {strategy!r}")
            elapsed = time.perf_counter() - t0
            ok = throw.violation(x)[0] <= FEASIBLE_TOL
            out[row] = (float(throw.distance(x)[0]) if ok else 0.0, elapsed)
    return out


@dataclass(frozen=True)
class StrategyRow:
    """One strategy: success_pct (within 5 % of best), hit_pct (within 0.1 %), average [m],
    best [m], time_ms: mean wall time per repetition [ms] (measured in the worker)."""

    strategy: str
    best: float
    average: float
    success_pct: float
    hit_pct: float
    time_ms: float
    repeats: int


@dataclass(frozen=True)
class GlobalComparison:
    """Strategies compared on one arm's RSOP. best_known [m]: the farthest throw any of them found."""

    arm: str
    procedure: str
    repeats: int
    seed: int
    best_known: float
    rows: tuple
    wall_time_s: float
    local: str = DEFAULT_LOCAL

    def to_dict(self) -> dict:
        return {"experiment": "global_comparison", "arm": self.arm, "procedure": self.procedure,
                "local": self.local,
                "repeats": self.repeats, "seed": self.seed, "best_known": self.best_known,
                "success_tolerance": SUCCESS_TOLERANCE, "hit_tolerance": HIT_TOLERANCE,
                "wall_time_s": self.wall_time_s, "rows": [jsonable(r) for r in self.rows]}


def compare_global(arm: Arm | ThrowProblem, *, repeats: int = 100, best_of=DEFAULT_BEST_OF,
                   procedure: str = "opt9", differential: bool = True, seed: int = 0,
                   jobs: int | None = None, backend: str = "loky", scheduler: str | None = None,
                   progress: bool = False, name: str | None = None, local: str = DEFAULT_LOCAL) -> GlobalComparison:
    """Compare best-of-N of a study procedure, the multi-start solve and differential evolution."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    problem = problem_for(arm, "rsop") if isinstance(arm, Arm) else arm
    name = name or (arm.name if isinstance(arm, Arm) else "arm")
    procedure = check_procedure(procedure)
    jobs = jobs or default_jobs()
    strategies = [(f"best_of_{n}", "best_of", int(n), 100 * procedure_number(procedure) + int(n))
                  for n in best_of]
    strategies.append(("multistart", "multistart", 1, 90001))
    if differential:
        strategies.append(("differential_evolution", "differential_evolution", 1, 90002))
    size = max(1, min(25, repeats // (2 * jobs) or 1))
    local = check_local(local)
    tasks = [(problem, kind, n, procedure, seed, stream, chunk, local)
             for _, kind, n, stream in strategies for chunk in batches(range(repeats), size)]
    t0 = time.perf_counter()
    outcomes = run_tasks(_run_strategy, tasks, jobs=jobs, backend=backend, scheduler=scheduler,
                         progress=progress, desc=f"global {name}", total=repeats * len(strategies))
    wall = time.perf_counter() - t0
    per = {label: np.concatenate([o for t, o in zip(tasks, outcomes) if t[5] == stream])
           for label, _, _, stream in strategies}
    best_known = max(float(v[:, 0].max()) for v in per.values())
    rows = []
    for label, _, _, _ in strategies:
        d, t = per[label][:, 0], per[label][:, 1]
        rows.append(StrategyRow(strategy=label, best=float(d.max()), average=float(d.mean()),
                                success_pct=float(100 * np.mean(d >= (1 - SUCCESS_TOLERANCE) * best_known)),
                                hit_pct=float(100 * np.mean(d >= (1 - HIT_TOLERANCE) * best_known)),
                                time_ms=float(1e3 * t.mean()), repeats=repeats))
    return GlobalComparison(arm=name, procedure=procedure, repeats=repeats, seed=seed,
                            best_known=best_known, rows=tuple(rows), wall_time_s=wall,
                            local=local)
