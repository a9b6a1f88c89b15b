"""Stage 2, optimisation: the RSOP and KTOP over release states, their solvers, and the solution."""

from simthrow.optimize.problems import Objective, ProblemKind, ThrowProblem
from simthrow.optimize.solution import ThrowSolution
from simthrow.optimize.solve import optimize, problem_for

__all__ = ["Objective", "ProblemKind", "ThrowProblem", "ThrowSolution", "optimize", "problem_for"]
