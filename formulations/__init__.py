"""Supervisory programs, independent of any solver (imported as ``saropt.formulations``).

``SupervisorProblem`` is the plain data a supervisor call sees; ``evaluate`` and
``check_feasible`` are the exact objective J and the constraints every backend is
scored by; the program builders turn a problem into a MILP or a convex relaxation.
"""

from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.evaluator import Evaluation, check_feasible, evaluate, objective

__all__ = ["SupervisorProblem", "Evaluation", "evaluate", "objective", "check_feasible"]
