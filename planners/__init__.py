"""Planners for active change detection: which object to inspect next.

``vsg_sim.planners.tsp`` holds the open-path TSP solvers (the only OR-Tools import); ``vsg_sim.planners.base``
the interface (:class:`PlanningProblem`, :class:`Observation`, :class:`Planner`,
:func:`simulate_on_matrix`); ``vsg_sim.planners.registry`` the names. See each module's docstring.
"""

from vsg_sim.planners.base import (
    GroundTruth,
    Observation,
    Planner,
    PlanningProblem,
    SimulationResult,
    combine_change_probabilities,
    simulate_on_matrix,
)
from vsg_sim.planners.registry import (
    PLANNERS,
    UnknownPlannerError,
    available_planners,
    make_planner,
    register_planner,
)
from vsg_sim.planners.tsp import TspConfig, TspResult, solve_k_of_open_path, solve_open_path

__all__ = [
    "PLANNERS",
    "GroundTruth",
    "Observation",
    "Planner",
    "PlanningProblem",
    "SimulationResult",
    "TspConfig",
    "TspResult",
    "UnknownPlannerError",
    "available_planners",
    "combine_change_probabilities",
    "make_planner",
    "register_planner",
    "simulate_on_matrix",
    "solve_k_of_open_path",
    "solve_open_path",
]
