"""Coverage: one open TSP path over every non-structural object of the prior map."""

from __future__ import annotations

from vsg_sim.planners.base import (
    Observation,
    PlanningProblem,
    QueuePlanner,
    RealisedChanges,
    plan_path,
)
from vsg_sim.planners.tsp import TspConfig

__all__ = ["CoveragePlanner"]


class CoveragePlanner(QueuePlanner):
    """Visit every non-structural object along one TSP path from the start until n are found.

    Uses no predictions. The path is planned once at :meth:`reset`.
    """

    name = "coverage"
    label = "Coverage"
    colour = "#7f7f7f"  # grey: the baseline

    def __init__(self, tsp_config: TspConfig | None = None) -> None:
        super().__init__()
        self.tsp_config = tsp_config

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        self._queue = plan_path(problem, 0, problem.candidates, self.tsp_config)

    def _next_target(self, observation: Observation) -> int | None:
        return self._pop_unvisited(observation)
