"""The adaptive planner's posterior: support cascades, scene activity, and its fitted prior."""

from __future__ import annotations

import numpy as np
import pytest

from vsg_sim.planners import Observation, PlanningProblem, make_planner, simulate_on_matrix
from vsg_sim.planners.adaptive import DEFAULT_ACTIVITY_GRID, AdaptivePlanner, fit_activity_prior
from vsg_sim.planners.synthetic import random_problem
from vsg_sim.planners.tsp import TspConfig

FAST = TspConfig(deterministic=True, ils_iterations=5)


def _problem(probs: np.ndarray, supports: np.ndarray | None, n: int = 1) -> PlanningProblem:
    k = probs.shape[0]
    pts = np.arange(k + 1, dtype=float)
    return PlanningProblem(
        instance_ids=np.arange(1, k + 1),
        class_ids=np.zeros(k, dtype=np.int64),
        centroids=np.zeros((k, 3)),
        structural=np.zeros(k, dtype=bool),
        distances=np.abs(pts[:, None] - pts[None, :]),
        n_changes=n,
        change_probs=probs,
        has_state=np.ones(k, dtype=bool),
        supports=supports,
    )


def _seen(k: int, visited: dict[int, bool]) -> Observation:
    vis = np.zeros(k, dtype=bool)
    ch = np.zeros(k, dtype=bool)
    for i, c in visited.items():
        vis[i], ch[i] = True, c
    return Observation(0, vis, ch, 0.0)


# a table (0) that moves with probability 0.3, a cup on it (1), a lone chair (2)
PROBS = np.array([[0.0, 0.3, 0.0], [0.0, 0.4, 0.0], [0.0, 0.2, 0.0]])
SUPPORTS = np.array([-1, 0, -1])


def test_without_observations_the_marginals_are_kept() -> None:
    planner = AdaptivePlanner(tsp_config=FAST)
    planner.reset(_problem(PROBS, SUPPORTS, n=2))
    p = planner._predictive(_seen(3, {}))
    assert p == pytest.approx([0.3, 0.4, 0.2], abs=1e-5)


def test_a_moved_support_makes_its_load_certain() -> None:
    planner = AdaptivePlanner(tsp_config=FAST)
    planner.reset(_problem(PROBS, SUPPORTS, n=2))
    p = planner._predictive(_seen(3, {0: True}))
    assert p[1] == pytest.approx(1.0, abs=1e-5)  # the cup rode along
    assert p[2] == pytest.approx(0.2, abs=1e-5)  # the chair is not on the table


def test_an_unchanged_load_rules_the_support_move_out() -> None:
    planner = AdaptivePlanner(tsp_config=FAST)
    planner.reset(_problem(PROBS, SUPPORTS, n=2))
    p = planner._predictive(_seen(3, {1: False}))
    assert p[0] == pytest.approx(0.0, abs=1e-5)
    # a changed cup raises the table's move: P(M | cup changed) = 0.3 / 0.4
    p = planner._predictive(_seen(3, {1: True}))
    assert p[0] == pytest.approx(0.3 / 0.4, abs=1e-5)


def test_an_unchanged_support_leaves_the_load_its_own_chance() -> None:
    planner = AdaptivePlanner(tsp_config=FAST)
    planner.reset(_problem(PROBS, SUPPORTS, n=2))
    p = planner._predictive(_seen(3, {0: False}))
    assert p[1] == pytest.approx(1 - 0.6 / 0.7, abs=1e-5)  # own = 1 - (1 - 0.4) / (1 - 0.3)


def test_activity_posterior_follows_what_was_seen() -> None:
    weights = np.exp(-0.5 * (DEFAULT_ACTIVITY_GRID / 0.7) ** 2)
    probs = np.tile([0.0, 0.2, 0.0], (10, 1))
    planner = AdaptivePlanner(activity_weights=weights, cascades=False, tsp_config=FAST)
    planner.reset(_problem(probs, None))
    before = planner._predictive(_seen(10, {}))[9]
    busy = planner._predictive(_seen(10, dict.fromkeys(range(5), True)))[9]
    quiet = planner._predictive(_seen(10, dict.fromkeys(range(5), False)))[9]
    assert quiet < before < busy
    assert planner.posterior_activity.sum() == pytest.approx(1.0)


def test_fit_activity_prior_recovers_an_offset() -> None:
    rng = np.random.default_rng(0)
    predicted, outcomes = [], []
    for _ in range(300):
        p = rng.uniform(0.05, 0.4, 30)
        true = 1 / (1 + np.exp(-(np.log(p / (1 - p)) + 1.0)))  # every pair busier by +1
        predicted.append(p)
        outcomes.append(rng.random(30) < true)
    pi = fit_activity_prior(predicted, outcomes)
    assert pi.sum() == pytest.approx(1.0)
    assert DEFAULT_ACTIVITY_GRID[int(np.argmax(pi))] == pytest.approx(1.0)


def test_neutral_adaptive_planner_is_the_expected_distance_planner() -> None:
    rng = np.random.default_rng(4)
    for _ in range(4):
        ep = random_problem(rng, 14, int(rng.integers(1, 4)))
        a = simulate_on_matrix(
            AdaptivePlanner(cascades=False, tsp_config=FAST), ep.problem, ep.changed
        )
        e = simulate_on_matrix(
            make_planner("expected_distance", tsp_config=FAST), ep.problem, ep.changed
        )
        assert a.order == e.order


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="activity_weights"):
        AdaptivePlanner(activity_weights=[1.0, 2.0])
    with pytest.raises(ValueError, match="detection"):
        AdaptivePlanner(detection=0.0)
    with pytest.raises(ValueError, match="supports"):
        _problem(PROBS, np.array([-1, 5, -1]))
    with pytest.raises(ValueError, match="outcome"):
        fit_activity_prior([np.ones(3) * 0.1], [])
