"""The lookahead planner: its one-step values, an instance where seeing first pays, valid play."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from vsg_sim.planners import Observation, PlanningProblem, make_planner, simulate_on_matrix
from vsg_sim.planners.adaptive import AdaptivePlanner
from vsg_sim.planners.lookahead import LookaheadPlanner
from vsg_sim.planners.synthetic import random_problem
from vsg_sim.planners.tsp import TspConfig

FAST = TspConfig(deterministic=True, ils_iterations=5)

# A support (0) with two objects on it (1, 2) and three lone objects, n = 3: the start (row 0)
# and the six objects in a 4 m square; each object's own chance of moving.
POINTS = np.array([[0.7, 1.6], [3.6, 2.2], [2.3, 0.8], [2.1, 2.1], [0.4, 3.9], [2.3, 0.0],
                   [3.1, 3.9]])  # fmt: skip
OWN = np.array([0.39, 0.26, 0.19, 0.44, 0.2, 0.39])
SUPPORTS = np.array([-1, 0, 0, -1, -1, -1])


def _cascade_problem(n: int) -> PlanningProblem:
    k = OWN.size
    probs = np.zeros((k, 3))
    probs[:, 1] = OWN
    probs[1:3, 1] = 1.0 - (1.0 - OWN[0]) * (1.0 - OWN[1:3])  # the marginals of the load
    return PlanningProblem(
        instance_ids=np.arange(1, k + 1),
        class_ids=np.zeros(k, dtype=np.int64),
        centroids=np.zeros((k, 3)),
        structural=np.zeros(k, dtype=bool),
        distances=np.linalg.norm(POINTS[:, None] - POINTS[None], axis=-1),
        n_changes=n,
        change_probs=probs,
        has_state=np.zeros(k, dtype=bool),
        supports=SUPPORTS,
    )


def _exact_expected_distance(planner: type[AdaptivePlanner], problem: PlanningProblem) -> float:
    """Mean metres to the n-th change over every outcome of the cascade law with at least n
    changes, each weighted by its probability (the planners are deterministic)."""
    total = weight = 0.0
    for bits in itertools.product([False, True], repeat=OWN.size):
        own = np.array(bits)
        changed = own | (SUPPORTS >= 0) & own[np.maximum(SUPPORTS, 0)]
        if changed.sum() < problem.n_changes:
            continue
        w = float(np.prod(np.where(own, OWN, 1.0 - OWN)))
        total += w * simulate_on_matrix(planner(tsp_config=FAST), problem, changed).distance
        weight += w
    return total / weight


def test_seeing_the_support_first_pays_in_exact_expectation() -> None:
    """The open plan cannot value that the support's outcome settles its load's; one step of
    lookahead can, and is shorter in exact expectation over the cascade law."""
    problem = _cascade_problem(n=3)
    adaptive = _exact_expected_distance(AdaptivePlanner, problem)
    lookahead = _exact_expected_distance(LookaheadPlanner, problem)
    assert lookahead < adaptive - 0.1


def test_the_open_plans_first_target_is_scored_no_worse_than_the_open_plan() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        ep = random_problem(rng, 12, int(rng.integers(2, 4)))
        planner = LookaheadPlanner(tsp_config=FAST)
        planner.reset(ep.problem)
        obs = Observation.initial(ep.problem.n_objects)
        chosen = planner.next_target(obs)
        assert planner.open_first in planner.last_q
        assert planner.last_q[planner.open_first] <= planner.last_expected + 1e-9
        assert planner.last_q[chosen] == min(planner.last_q.values())


def test_lookahead_plays_valid_episodes() -> None:
    rng = np.random.default_rng(5)
    for _ in range(4):
        ep = random_problem(rng, 15, int(rng.integers(1, 4)))
        trace = simulate_on_matrix(
            make_planner("lookahead", tsp_config=FAST), ep.problem, ep.changed
        )
        assert len(set(trace.order)) == len(trace.order)
        assert trace.success == (ep.changed[ep.problem.candidates].sum() >= ep.problem.n_changes)


def test_bad_width() -> None:
    with pytest.raises(ValueError, match="width"):
        LookaheadPlanner(width=0)
