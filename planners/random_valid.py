"""A random valid planner: the floor every other planner must beat."""

from __future__ import annotations

import numpy as np

from vsg_sim.planners.base import Observation, Planner, PlanningProblem, RealisedChanges
from vsg_sim.planners.tsp import TspConfig

__all__ = ["RandomValidPlanner"]


class RandomValidPlanner(Planner):
    """Uniformly random among the objects not yet visited (draws from ``problem.rng``).

    Args:
        tsp_config: accepted for the uniform call of the runners, unused.
    """

    name = "random"
    label = "random valid"
    colour = "#8c564b"  # brown

    def __init__(self, tsp_config: TspConfig | None = None) -> None:
        super().__init__()

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        self._rng = problem.rng

    def _next_target(self, observation: Observation) -> int | None:
        allowed = np.flatnonzero(~observation.visited & ~self.problem.structural)
        if len(allowed) == 0:
            return None
        return int(self._rng.choice(allowed))
