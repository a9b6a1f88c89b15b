"""Every experiment of the results page, run in one go and written to one folder."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from simthrow.experiments import report
from simthrow.experiments.design import rr_design, sixr_design
from simthrow.experiments.global_compare import compare_global
from simthrow.experiments.ktop import STUDY_ACCELS, ktop_sweep
from simthrow.experiments.pendulum import pendulum_curves
from simthrow.experiments.rsop import STUDY_TRIALS, rsop_table
from simthrow.io import atomic_write
from simthrow.model.arm import BUILTIN_ARMS, Arm

SUITE_JERK = 10.0
"""Jerk limit [rad/s^3] of the jerk-limited KTOP sweep on the results page (not from the study: a
value at which the jerk phases need noticeably more room at the higher acceleration limits)."""

SUITE_REPEATS = 100
"""Repetitions per strategy in the best-of-N / global optimiser comparison."""


def run_all(out_dir: str | Path, page: str | Path | None = None, *, trials: int = STUDY_TRIALS,
            repeats: int = SUITE_REPEATS, jerk: float = SUITE_JERK, seed: int = 0, jobs: int | None = None,
            backend: str = "loky", scheduler: str | None = None, progress: bool = False,
            arms=tuple(BUILTIN_ARMS), design_points: int = 41, design_step: float = 0.025,
            local: str = "sqp") -> dict:
    """Run the RSOP tables and KTOP sweeps (without and with jerk), each under the study's conditions
    (+-360 deg RSOP bounds, uniform KTOP guesses, Average guess the procedure's own objective; the
    plain file names) and the model's (the model's bounds, feasible guesses, Eq. 11 Average guess;
    names with the suffixes of :data:`report.MODEL_SUFFIX`), both design studies, the pendulum
    and the global comparison; write every output into ``out_dir`` and, if given, the results page.
    Returns the records by experiment. local: the local solver of the procedure trials, the KTOP
    sweeps and the comparison ("sqp" or "slsqp"; the design studies use the default solve)."""
    out_dir = report.prepare_out_dir(out_dir)
    kw: dict[str, Any] = dict(seed=seed, jobs=jobs, backend=backend, scheduler=scheduler, progress=progress)
    built = [Arm.builtin(a) for a in arms]
    tables = [rsop_table(a, trials=trials, local=local, bounds="study", average_guess="own", **kw) for a in built]
    tables_model = [rsop_table(a, trials=trials, local=local, bounds="model", average_guess="eq11", **kw)
                    for a in built]
    for t, m in zip(tables, tables_model):
        report.write_rsop_table(out_dir, t)
        report.write_rsop_table(out_dir, m, report.MODEL_SUFFIX["rsop"])
    sweeps, sweeps_model = [], []
    for a in built:
        for j in (None, jerk):
            sweeps.append(ktop_sweep(a, accels=STUDY_ACCELS, jerk=j, trials=trials, local=local,
                                     guesses="uniform", average_guess="own", **kw))
            sweeps_model.append(ktop_sweep(a, accels=STUDY_ACCELS, jerk=j, trials=trials, local=local,
                                           guesses="feasible", average_guess="eq11", **kw))
    report.write_ktop_sweeps(out_dir, sweeps)
    report.write_ktop_sweeps(out_dir, sweeps_model, report.MODEL_SUFFIX["ktop"])
    rr = rr_design(points=design_points, **kw)
    report.write_rr_design(out_dir, rr)
    sixr = sixr_design(step=design_step, **kw)
    report.write_sixr_design(out_dir, sixr)
    pend = pendulum_curves()
    report.write_pendulum(out_dir, pend)
    comparisons = [compare_global(a, repeats=repeats, local=local, **kw) for a in built]
    report.write_comparisons(out_dir, comparisons)
    records = {"rsop": tables, "rsop_model": tables_model, "ktop": sweeps, "ktop_model": sweeps_model,
               "design_rr": rr, "design_6r": sixr, "pendulum": pend,
               "global": comparisons}
    if page is not None:
        page = Path(page)
        page.parent.mkdir(parents=True, exist_ok=True)
        settings = {"trials": trials, "seed": seed, "jobs": tables[0].jobs if tables else jobs,
                    "backend": backend, "local": local, "load": os.getloadavg()}
        atomic_write(page, report.results_page(out_dir, page, rsop=tables, sweeps=sweeps, rr=rr, sixr=sixr,
                                               pendulum=pend, comparisons=comparisons, settings=settings,
                                               rsop_model=tables_model, sweeps_model=sweeps_model))
    return records
