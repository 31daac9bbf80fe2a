"""Supervisory programs, independent of any solver (imported as ``saropt.formulations``).

``SupervisorProblem`` is the plain data a supervisor call sees; ``evaluate`` and
``check_feasible`` are the exact objective J and the constraints every backend is
scored by; the program builders turn a problem into a MILP or a convex relaxation.
"""

from saropt.formulations.evaluator import Evaluation, check_feasible, evaluate, objective
from saropt.formulations.problem import SupervisorProblem

__all__ = ["Evaluation", "SupervisorProblem", "check_feasible", "evaluate", "objective"]
