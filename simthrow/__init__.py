"""simthrow: maximal-distance robot throwing.

Release-state (RSOP) and kinematic-trajectory (KTOP) optimisation for serial hinge arms described in
MJCF, Ruckig trajectories, MuJoCo validation of the throw, off-screen rendering.
"""

import os as _os

# MuJoCo reads MUJOCO_GL when it is imported: choose the off-screen EGL backend before any submodule
# imports mujoco, unless the user chose a backend already.
_os.environ.setdefault("MUJOCO_GL", "egl")

# The optimisation problems are tiny (2n <= 14 variables): multithreaded BLAS only adds overhead, and
# scipy's SLSQP rounds differently with more than one OpenBLAS thread, so results would depend on the
# machine's core count. One thread unless the user chose otherwise (effective when simthrow is
# imported before numpy, as the command line does; experiment workers set it themselves).
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"

# isort: off
# (The package's imports follow the environment set-up above on purpose; kept in hand-aligned form.)
from simthrow.errors import (InfeasibleError, InputError, LimitError, ModelError, RenderError,  # noqa: E402
                             SimthrowError, SimulationError)
from simthrow.flight import (BALLS, SEA_LEVEL, VACUUM, Air, Ball, DragFlight, FlightModel, VacuumFlight,  # noqa: E402
                             ball_named)
from simthrow.model.arm import Arm  # noqa: E402
from simthrow.model.limits import LimitOverrides, Limits, displacement, resolve_limits  # noqa: E402
from simthrow.optimize.problems import Objective, ProblemKind, ThrowProblem  # noqa: E402
from simthrow.optimize.solution import ThrowSolution  # noqa: E402
from simthrow.optimize.solve import optimize, problem_for  # noqa: E402
from simthrow.pipeline import (ThrowConfig, ThrowPlan, ValidationReport, Verdict, VideoOptions, plan,  # noqa: E402
                               run, validate)
from simthrow.simulate.rollout import Gains, Rollout, simulate  # noqa: E402
from simthrow.trajectory.throw import ThrowTrajectory, plan_throw  # noqa: E402
# isort: on

__all__ = [
    "Air", "Arm", "BALLS", "Ball", "DragFlight", "FlightModel", "SEA_LEVEL", "ball_named", "Gains", "InfeasibleError",
    "InputError", "LimitError", "LimitOverrides", "Limits",
    "ModelError", "Objective", "ProblemKind", "RenderError", "Rollout", "SimthrowError", "SimulationError",
    "ThrowConfig", "ThrowPlan", "ThrowProblem", "ThrowSolution", "ThrowTrajectory", "VACUUM", "VacuumFlight",
    "ValidationReport", "Verdict", "VideoOptions", "__version__", "displacement", "optimize", "plan",
    "plan_throw", "problem_for", "resolve_limits", "run", "simulate", "validate",
]
