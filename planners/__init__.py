"""Planners for active change detection: which object to inspect next.

The face of the part:

* the interface (:mod:`~vsg_sim.planners.base`): :class:`PlanningProblem` (what a planner
  knows), :class:`Observation` (what it sensed so far), :class:`Planner` (its name, label,
  colour and :class:`Need` s), :class:`RealisedChanges` (what only the oracle reads);
* the registry (:mod:`~vsg_sim.planners.registry`): :func:`make_planner`,
  :func:`prepare_planner` (a planner with its needs met), :func:`available_planners`,
  :func:`register_planner`;
* the one episode loop (:mod:`~vsg_sim.planners.episode`): :func:`run_episode` against an
  :class:`Inspector` (:class:`MatrixInspector` here; the MuJoCo one in
  :mod:`vsg_sim.envs.inspection`), and :func:`simulate_on_matrix`;
* the open-path TSP solvers (:mod:`~vsg_sim.planners.tsp`, the only OR-Tools import) and the
  planners' colours (:mod:`~vsg_sim.planners.palette`).
"""

from vsg_sim.planners.base import (
    Observation,
    Planner,
    PlanningProblem,
    RealisedChanges,
    combine_change_probabilities,
)
from vsg_sim.planners.episode import (
    EpisodeTrace,
    Inspection,
    Inspector,
    MatrixInspector,
    run_episode,
    simulate_on_matrix,
)
from vsg_sim.planners.needs import Need
from vsg_sim.planners.palette import planner_colour, planner_rgb
from vsg_sim.planners.registry import (
    PLANNERS,
    UnknownPlannerError,
    available_planners,
    make_planner,
    planner_class,
    prepare_planner,
    register_planner,
)
from vsg_sim.planners.tsp import TspConfig, TspResult, solve_k_of_open_path, solve_open_path

__all__ = [
    "PLANNERS",
    "EpisodeTrace",
    "Inspection",
    "Inspector",
    "MatrixInspector",
    "Need",
    "Observation",
    "Planner",
    "PlanningProblem",
    "RealisedChanges",
    "TspConfig",
    "TspResult",
    "UnknownPlannerError",
    "available_planners",
    "combine_change_probabilities",
    "make_planner",
    "planner_class",
    "planner_colour",
    "planner_rgb",
    "prepare_planner",
    "register_planner",
    "run_episode",
    "simulate_on_matrix",
    "solve_k_of_open_path",
    "solve_open_path",
]
