"""The line-of-sight detection forecast: its fit, the bins, and the planner that uses it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vsg_sim.planners import Observation, PlanningProblem, make_planner, simulate_on_matrix
from vsg_sim.planners.lookahead import SightedLookaheadPlanner
from vsg_sim.planners.sighted import (
    SIGHT_BINS,
    SightedAdaptivePlanner,
    fit_sight_detection,
    sight_bin,
)
from vsg_sim.planners.synthetic import random_problem
from vsg_sim.planners.tsp import TspConfig

FAST = TspConfig(deterministic=True, ils_iterations=5)
#: Half the changes of unseen objects are reported, all the others (before smoothing).
TABLE = {"bins": [0, 1], "rate": [0.1, 0.95]}


def _two_objects(line_of_sight: list[int] | None) -> PlanningProblem:
    """Two objects 1 m either side of the start, equally likely to have changed."""
    pts = np.array([0.0, -1.0, 1.0])
    return PlanningProblem(
        instance_ids=np.array([1, 2]),
        class_ids=np.zeros(2, dtype=np.int64),
        centroids=np.zeros((2, 3)),
        structural=np.zeros(2, dtype=bool),
        distances=np.abs(pts[:, None] - pts[None, :]),
        n_changes=1,
        change_probs=np.array([[0.0, 0.5, 0.0], [0.0, 0.5, 0.0]]),
        has_state=np.zeros(2, dtype=bool),
        line_of_sight=None if line_of_sight is None else np.array(line_of_sight),
    )


def test_bins_and_the_smoothed_fit() -> None:
    assert sight_bin([0, 1, 2, 3, 4, 5, 40]).tolist() == [0, 1, 2, 3, 3, 4, 4]
    fit = fit_sight_detection(
        [np.array([0, 0, 7, 7]), np.array([0, 9])],
        [np.array([True, True, True, False]), np.array([True, True])],
        [np.array([False, True, True, True]), np.array([False, True])],
    )
    assert fit["bins"] == list(SIGHT_BINS)
    assert fit["changes"] == [3, 0, 0, 0, 2]  # the unchanged object does not count
    assert fit["reported"] == [1, 0, 0, 0, 2]
    assert fit["rate"][0] == pytest.approx(2 / 5) and fit["rate"][4] == pytest.approx(3 / 4)
    assert fit["rate"][1] == pytest.approx(0.5)  # no data: the smoothing's 1/2


def test_the_poorly_seen_object_counts_for_less() -> None:
    planner = SightedAdaptivePlanner(TABLE, tsp_config=FAST)
    planner.reset(_two_objects([0, 6]))
    p = planner._predictive(Observation.initial(2))
    assert p == pytest.approx([0.05, 0.475], abs=1e-5)
    assert planner.next_target(Observation.initial(2)) == 1  # the one it will see
    plain = make_planner("adaptive", tsp_config=FAST)
    plain.reset(_two_objects([0, 6]))
    assert plain.next_target(Observation.initial(2)) == 0  # level: the first


def test_an_unchanged_reading_of_an_unseen_support_says_little() -> None:
    """The cascade posterior weighs a reading by how well the object was seen."""
    probs = np.array([[0.0, 0.3, 0.0], [0.0, 0.4, 0.0], [0.0, 0.2, 0.0]])
    pts = np.arange(4, dtype=float)
    problem = PlanningProblem(
        instance_ids=np.arange(1, 4), class_ids=np.zeros(3, dtype=np.int64),
        centroids=np.zeros((3, 3)), structural=np.zeros(3, dtype=bool),
        distances=np.abs(pts[:, None] - pts[None, :]), n_changes=2, change_probs=probs,
        has_state=np.zeros(3, dtype=bool), supports=np.array([-1, 0, -1]),
        line_of_sight=np.array([0, 6, 6]),
    )  # fmt: skip
    seen = Observation(1, np.array([True, False, False]), np.zeros(3, dtype=bool))
    sighted = SightedAdaptivePlanner(TABLE, tsp_config=FAST)
    sighted.reset(problem)
    plain = make_planner("adaptive", tsp_config=FAST)
    plain.reset(problem)
    # the table (0) read unchanged: the cup (1) on it keeps more of its chance when the
    # table was hardly seen
    assert sighted._predictive(seen)[1] / 0.95 > plain._predictive(seen)[1] + 0.05


def test_sighted_planners_play_valid_episodes() -> None:
    rng = np.random.default_rng(2)
    for cls in (SightedAdaptivePlanner, SightedLookaheadPlanner):
        for _ in range(3):
            ep = random_problem(rng, 12, int(rng.integers(1, 4)))
            los = rng.integers(0, 8, ep.problem.n_objects)
            problem = replace(ep.problem, line_of_sight=los)
            trace = simulate_on_matrix(cls(TABLE, tsp_config=FAST), problem, ep.changed)
            assert len(set(trace.order)) == len(trace.order)


def test_bad_tables_and_a_problem_without_line_of_sight() -> None:
    with pytest.raises(ValueError, match="detection_by_sight"):
        SightedAdaptivePlanner(None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="increasing bins"):
        SightedAdaptivePlanner({"bins": [1, 2], "rate": [0.5, 0.5]})
    with pytest.raises(ValueError, match="increasing bins"):
        SightedAdaptivePlanner({"bins": [0, 2], "rate": [0.0, 0.5]})
    with pytest.raises(ValueError, match="line_of_sight"):
        SightedAdaptivePlanner(TABLE).reset(_two_objects(None))
    with pytest.raises(ValueError, match="line_of_sight"):
        _two_objects([0, -1])
