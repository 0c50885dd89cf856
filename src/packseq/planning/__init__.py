"""Planning: the options and method registry (:mod:`.options`), and whole episodes and sessions (:mod:`.planner`)."""

from packseq.planning.options import DEFAULT_STACK_HEIGHT, Method, PlanOptions, get_method, methods_for
from packseq.planning.planner import Plan, Planner, PlanningSession

__all__ = [
    "DEFAULT_STACK_HEIGHT",
    "Method",
    "Plan",
    "PlanOptions",
    "Planner",
    "PlanningSession",
    "get_method",
    "methods_for",
]
