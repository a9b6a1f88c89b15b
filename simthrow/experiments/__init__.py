"""The study's numerical experiments and design studies (spec sections 3, 4 and 6), run in parallel.

- :func:`rsop_table`: Best, Average, Average guess, Success and Time of Opt1..Opt11 on an arm's RSOP;
- :func:`ktop_sweep`: the same measures of the KTOP over a list of acceleration limits (and a jerk limit);
- :func:`rr_design`, :func:`sixr_design`: link lengths as design variables, arms edited with MjSpec;
- :func:`pendulum_curves`: Eq. 11 and Eq. 12 of a one-link pendulum over its joint angle;
- :func:`compare_global`: the study's best-of-N strategy against global optimisers;
- :func:`run_all`: everything on the results page, written by :mod:`simthrow.experiments.report`.
"""

from simthrow.experiments.design import rr_arm, rr_design, sixr_arm, sixr_design
from simthrow.experiments.global_compare import compare_global
from simthrow.experiments.ktop import ktop_sweep
from simthrow.experiments.pendulum import pendulum_arm, pendulum_curves
from simthrow.experiments.rsop import rsop_table
from simthrow.experiments.suite import run_all

__all__ = ["compare_global", "ktop_sweep", "pendulum_arm", "pendulum_curves", "rr_arm", "rr_design",
           "rsop_table", "run_all", "sixr_arm", "sixr_design"]
