"""The one episode loop: what counts as found, what a leg costs, when an episode ends."""

from __future__ import annotations

import numpy as np
import pytest

from vsg_sim.planners import (
    Inspection,
    MatrixInspector,
    Observation,
    Planner,
    PlanningProblem,
    RealisedChanges,
    make_planner,
    run_episode,
)
from vsg_sim.planners.tsp import TspConfig

N = 4


def _problem(n_changes: int = 2) -> PlanningProblem:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    return PlanningProblem(
        instance_ids=np.arange(1, N + 1),
        class_ids=np.zeros(N, dtype=np.int64),
        centroids=np.c_[pts[1:], np.zeros(N)],
        structural=np.zeros(N, dtype=bool),
        distances=dist,
        n_changes=n_changes,
    )


class _InOrder(Planner):
    """Objects 0, 1, 2, ... (what it saw is recorded, to check the observations)."""

    name = "in_order_test"

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        self.seen: list[Observation] = []

    def _next_target(self, observation: Observation) -> int | None:
        self.seen.append(observation)
        left = np.flatnonzero(~observation.visited)
        return int(left[0]) if left.size else None


class _Scripted:
    """An inspector with fixed answers per target."""

    def __init__(self, answers: dict[int, Inspection]) -> None:
        self.answers = answers

    def start(self) -> tuple[tuple[float, float, float], ...]:
        return ((0.0, 0.0, 0.0),)

    def inspect(self, target: int) -> Inspection:
        return self.answers[target]


def test_found_changes_are_reported_and_counted_and_cost_what_was_driven() -> None:
    planner = _InOrder()
    inspector = _Scripted(
        {
            0: Inspection(1.5, ((0, True),), ((1.0, 0.0, 0.0),)),  # reported, not counted
            1: Inspection(2.0, ((1, True), (2, True)), ((2.0, 0.0, 0.0),)),  # sees 2 on the way
            2: Inspection(9.0, ((2, False),)),
            3: Inspection(1.0, ((3, True),)),
        }
    )
    counts = np.array([False, True, True, True])
    trace = run_episode(planner, _problem(2), inspector, counts=counts)
    assert trace.success and trace.order == [0, 1]  # 1 and 2 found at the second stop
    assert trace.distance_to_change == [3.5, 3.5] and trace.distance == 3.5
    assert trace.trajectory == [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2.0, 0.0, 0.0)]
    second = planner.seen[1]
    assert second.current_node == 1 and second.visited.tolist() == [True, False, False, False]
    assert not second.changed.any()  # a change of a kind that does not count is not found


def test_a_charge_matrix_replaces_the_driven_metres() -> None:
    charge = np.full((N + 1, N + 1), 10.0)
    inspector = MatrixInspector(_problem().distances, np.ones(N, dtype=bool))
    trace = run_episode(_InOrder(), _problem(2), inspector, charge=charge)
    assert trace.distance_to_change == [10.0, 20.0]


def test_the_inspector_can_end_the_episode() -> None:
    inspector = _Scripted({0: Inspection(1.0, ((0, False),), ended=True)})
    trace = run_episode(_InOrder(), _problem(1), inspector)
    assert not trace.success and trace.order == [0] and trace.distance == 1.0


def test_the_matrix_inspector_and_the_oracle_find_the_shortest_n() -> None:
    changed = np.array([False, True, False, True])
    problem = _problem(2)
    oracle = make_planner("oracle", tsp_config=TspConfig(deterministic=True))
    trace = run_episode(
        oracle,
        problem,
        MatrixInspector(problem.distances, changed),
        realised=RealisedChanges(changed),
    )
    assert trace.success and trace.order == [1, 3] and trace.distance == pytest.approx(4.0)
    with pytest.raises(ValueError, match="pass realised="):
        run_episode(make_planner("oracle"), problem, MatrixInspector(problem.distances, changed))


def test_bad_arguments_are_named() -> None:
    problem = _problem()
    inspector = MatrixInspector(problem.distances, np.zeros(N, dtype=bool))
    with pytest.raises(ValueError, match="charge must have shape"):
        run_episode(_InOrder(), problem, inspector, charge=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="counts"):
        run_episode(_InOrder(), problem, inspector, counts=np.zeros(3, dtype=bool))
    with pytest.raises(ValueError, match="points"):
        MatrixInspector(problem.distances, np.zeros(N, dtype=bool), points=[(0.0, 0.0, 0.0)])
