"""The oracle: the shortest path to n truly changed objects. **Reads ground truth.**"""

from __future__ import annotations

import numpy as np

from vsg_sim.planners.base import Observation, PlanningProblem, QueuePlanner, RealisedChanges
from vsg_sim.planners.needs import Need
from vsg_sim.planners.tsp import TspConfig, solve_k_of_open_path

__all__ = ["OraclePlanner"]


class OraclePlanner(QueuePlanner):
    """Visits only truly changed objects: the shortest open path over any ``n`` of them.

    Exact (:func:`vsg_sim.planners.tsp.solve_k_of_open_path` DP) while at most ``exact_max_targets``
    objects changed, a heuristic above. With the exact solution and noiseless sensing it is a
    lower bound on every planner's distance to the n-th change (distances obeying the triangle
    inequality, as shortest driving paths do). If fewer than ``n`` objects changed it visits them
    all and stops.
    """

    name = "oracle"
    label = "oracle (knows the changes)"
    colour = "#000000"  # black: the clairvoyant lower bound
    needs = frozenset({Need.REALISED_CHANGES})

    def __init__(self, tsp_config: TspConfig | None = None, exact_max_targets: int = 14) -> None:
        super().__init__()
        self.tsp_config = tsp_config
        self.exact_max_targets = exact_max_targets
        self.optimal = False

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        if realised is None:  # guarded by Planner.reset; kept for type narrowing
            raise ValueError("oracle needs the realised changes")
        changed = np.flatnonzero(realised.changed & ~problem.structural)
        res = solve_k_of_open_path(
            problem.distances,
            0,
            changed + 1,
            problem.n_changes,
            self.tsp_config,
            exact_max_targets=self.exact_max_targets,
        )
        self.optimal = res.optimal
        self._queue = [node - 1 for node in res.order]

    def _next_target(self, observation: Observation) -> int | None:
        return self._pop_unvisited(observation)
