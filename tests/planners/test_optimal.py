"""The Bayes-optimal DPs: hand-derived instances, brute force, the scenario DP against the
independent one, Monte-Carlo against the other planners, and the planner's contract."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from vsg_sim.planners import (
    MatrixInspector,
    Observation,
    PlanningProblem,
    combine_change_probabilities,
    make_planner,
    run_episode,
    simulate_on_matrix,
)
from vsg_sim.planners.bayes_optimal import TooManyCandidatesError
from vsg_sim.planners.episode import Inspection
from vsg_sim.planners.expected import expected_distance
from vsg_sim.planners.optimal import (
    at_least_tail,
    optimal_policy_independent,
    optimal_policy_scenarios,
    prob_at_least,
)
from vsg_sim.planners.synthetic import random_problem
from vsg_sim.planners.tsp import TspConfig

FAST = TspConfig(deterministic=True, solution_limit=10)


def _line(xs: list[float]) -> np.ndarray:
    """Distances between points on a line (node 0 first)."""
    x = np.asarray(xs, dtype=np.float64)
    return np.abs(x[:, None] - x[None, :])


def _euclid(rng: np.random.Generator, c: int) -> np.ndarray:
    pts = rng.uniform(0.0, 10.0, (c + 1, 2))
    return np.linalg.norm(pts[:, None] - pts[None], axis=-1)


def _all_outcomes(c: int) -> np.ndarray:
    """(2^C, C) every outcome vector."""
    return np.array(list(itertools.product([False, True], repeat=c)), dtype=bool)


def _product(outcomes: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.prod(np.where(outcomes, p, 1.0 - p), axis=1)


def _problem(dist: np.ndarray, n: int, p: np.ndarray) -> PlanningProblem:
    """A planning problem over ``len(p)`` non-structural objects; ``change_probs`` give each
    object the combined change probability ``p`` (instance column only)."""
    c = p.size
    probs = np.zeros((c, 3))
    probs[:, 2] = p
    return PlanningProblem(
        instance_ids=np.arange(1, c + 1),
        class_ids=np.zeros(c, dtype=np.int64),
        centroids=np.zeros((c, 3)),
        structural=np.zeros(c, dtype=bool),
        distances=dist,
        n_changes=n,
        change_probs=probs,
    )


# ---------------------------------------------------------------- instances derived by hand
def test_three_objects_n1_by_hand() -> None:
    """Start at x=0; A at -1 (p 0.5), B at +1 (p 0.3), C at +2 (p 0.9); n = 1.

    With n = 1 only the "nothing yet" branch goes on, so a policy is a visiting order and
    E = sum_k d_k P(no change before k). A,B,C: 1 + .5*2 + .35*1 = 2.35; A,C,B: 1 + .5*3 +
    .05*1 = 2.55; B,A,C: 1 + .7*2 + .35*3 = 3.45; B,C,A: 1 + .7*1 + .07*3 = 1.91; C,A,B: 2 +
    .1*3 + .05*2 = 2.40; C,B,A: 2 + .1*1 + .07*2 = 2.24. Optimal: B first (1.91), although
    the greedy p/d ratio picks A (0.5 vs 0.45 vs 0.3): B lies on the way to the likely C.
    Conditioned on at least one change (P = 1 - .5*.7*.1 = .965), E[D 1{S>=1}] for B,C,A is
    1*.965 + 1*P(B=0, S>=1) + 3*P(B=0, C=0, A=1) = .965 + .7*.95 + 3*.035 = 1.735, so the
    value is 1.735 / .965; the next best, C,B,A, gives (1.93 + .065 + .07) / .965 = 2.14.
    """
    dist = _line([0, -1, 1, 2])
    p = np.array([0.5, 0.3, 0.9])
    empty = np.zeros(3, dtype=bool)
    plain = optimal_policy_independent(dist, [1, 2, 3], p, 1, condition_on_at_least_n=False)
    assert plain.expected == pytest.approx(1.91, abs=1e-12)
    assert plain.next_candidate(0, empty, 0) == 1
    np.testing.assert_allclose(
        plain.action_values(0, empty, 0), [2.35, 1.91, 2.24], atol=1e-12
    )  # each first move, then optimal: A then B,C; B then C,A; C then B,A
    cond = optimal_policy_independent(dist, [1, 2, 3], p, 1)
    assert cond.expected == pytest.approx(1.735 / 0.965, abs=1e-12)
    assert cond.next_candidate(0, empty, 0) == 1
    assert cond.action_values(0, empty, 0)[2] == pytest.approx(2.065 / 0.965, abs=1e-12)


def test_four_objects_n2_adaptive_by_hand() -> None:
    """Start at x=0; A at 1 (p .9), B at 2 (p .9), C and D both at -3 (p 1); n = 2.

    Straight to C and D: 3 m, certain. A first (1 m): if A changed (.9), one more is needed:
    B next is 1 + .1 * 5 (back to C) = 1.5 < 4 (C); if A did not change, two are needed: C, D
    is 4 + 0 = 4 < 6 (B first: 1 + 5). So A first is 1 + .9 * 1.5 + .1 * 4 = 2.75, and the
    second move depends on A's outcome (B after a change, C after none). B first: 2 + .9 *
    (A: 1 + .1 * 4) + .1 * 5 = 3.76. The optimum is 2.75; conditioning changes nothing (C and D
    are certain changes).
    """
    dist = _line([0, 1, 2, -3, -3])
    p = np.array([0.9, 0.9, 1.0, 1.0])
    for cond in (False, True):
        pol = optimal_policy_independent(dist, [1, 2, 3, 4], p, 2, condition_on_at_least_n=cond)
        assert pol.expected == pytest.approx(2.75, abs=1e-12)
        np.testing.assert_allclose(
            pol.action_values(0, np.zeros(4, bool), 0), [2.75, 3.76, 3.0, 3.0], atol=1e-12
        )
        after_a = np.array([True, False, False, False])
        assert pol.next_candidate(1, after_a, 1) == 1  # A changed: B
        assert pol.next_candidate(1, after_a, 0) == 2  # A unchanged: C (D ties, higher index)
        assert pol.value(1, after_a, 1) == pytest.approx(1.5, abs=1e-12)


# ---------------------------------------------------------------- brute force
def _trees(left: frozenset[int]) -> Iterator[Any]:
    """Every deterministic policy tree over ``left``: ``(j, tree if unchanged, tree if
    changed)``, ``None`` when nothing is left."""
    if not left:
        yield None
        return
    for j in sorted(left):
        subtrees = list(_trees(left - {j}))
        for t0, t1 in itertools.product(subtrees, subtrees):
            yield (j, t0, t1)


def _tree_value(tree: Any, dist: np.ndarray, outcomes: np.ndarray, w: np.ndarray, n: int) -> float:
    """A policy tree's expected metres over weighted outcome vectors (nodes = index + 1)."""
    total = 0.0
    for o, weight in zip(outcomes, w, strict=True):
        node, found, metres, t = 0, 0, 0.0, tree
        while t is not None:
            j = t[0]
            metres += dist[node, j + 1]
            node = j + 1
            found += int(o[j])
            if found >= n:
                break
            t = t[2] if o[j] else t[1]
        total += weight * metres
    return total / w.sum()


def _bellman(
    dist: np.ndarray,
    outcomes: np.ndarray,
    w: np.ndarray,
    n: int,
    node: int,
    history: tuple[tuple[int, bool], ...],
) -> np.ndarray:
    """(C,) value of each next move by exhaustive recursion over every history (no
    memoisation, the belief filtered from the explicit outcome vectors; inf where visited)."""
    c = outcomes.shape[1]
    agree = np.ones(len(w), dtype=bool)
    for j, o in history:
        agree &= outcomes[:, j] == o
    out = np.full(c, np.inf)
    if sum(o for _, o in history) >= n or len(history) == c:
        return out
    seen = {j for j, _ in history}
    for j in range(c):
        if j in seen:
            continue
        value = dist[node, j + 1]
        for o in (False, True):
            mass = w[agree & (outcomes[:, j] == o)].sum() / w[agree].sum()
            if mass > 0:
                later = _bellman(dist, outcomes, w, n, j + 1, (*history, (j, o)))
                value += mass * (later.min() if np.isfinite(later).any() else 0.0)
        out[j] = value
    return out


def test_every_policy_tree_of_four_objects() -> None:
    """The DPs' values equal the best of all 576 policy trees, each scored on every outcome."""
    rng = np.random.default_rng(11)
    outcomes = _all_outcomes(4)
    for trial in range(4):
        dist = _euclid(rng, 4)
        p = rng.uniform(0.05, 0.95, 4)
        n = 1 + trial % 3
        w = _product(outcomes, p)
        keep = outcomes.sum(axis=1) >= n
        trees = list(_trees(frozenset(range(4))))
        assert len(trees) == 576
        best_plain = min(_tree_value(t, dist, outcomes, w, n) for t in trees)
        best_cond = min(_tree_value(t, dist, outcomes[keep], w[keep], n) for t in trees)
        nodes = [1, 2, 3, 4]
        plain = optimal_policy_independent(dist, nodes, p, n, condition_on_at_least_n=False)
        cond = optimal_policy_independent(dist, nodes, p, n)
        assert plain.expected == pytest.approx(best_plain, abs=1e-9)
        assert cond.expected == pytest.approx(best_cond, abs=1e-9)
        joint = rng.random(16) * (rng.random(16) < 0.7)  # any joint law, some outcomes absent
        joint[-1] += 0.1
        best_joint = min(_tree_value(t, dist, outcomes, joint, n) for t in trees)
        scen = optimal_policy_scenarios(
            dist, nodes, outcomes, n, joint, condition_on_at_least_n=False
        )
        assert scen.expected == pytest.approx(best_joint, abs=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bellman_recursion_without_memo_on_five_objects(seed: int) -> None:
    """Every first move's value equals exhaustive recursion, independent (conditioned or not)
    and arbitrary joint laws (sampled scenarios with repeats)."""
    rng = np.random.default_rng(seed)
    dist = _euclid(rng, 5)
    p = rng.uniform(0.05, 0.95, 5)
    n = int(rng.integers(1, 4))
    outcomes = _all_outcomes(5)
    w = _product(outcomes, p)
    nodes = np.arange(1, 6)
    empty = np.zeros(5, dtype=bool)
    for cond in (False, True):
        keep = (outcomes.sum(axis=1) >= n) | (not cond)
        brute = _bellman(dist, outcomes[keep], w[keep], n, 0, ())
        pol = optimal_policy_independent(dist, nodes, p, n, condition_on_at_least_n=cond)
        np.testing.assert_allclose(pol.action_values(0, empty, 0), brute, rtol=0, atol=1e-9)
    samples = rng.random((40, 5)) < rng.uniform(0.1, 0.9, 5)
    samples[:, 1] |= samples[:, 0]  # a cascade: 0 moves 1 along
    scen = optimal_policy_scenarios(dist, nodes, samples, n, condition_on_at_least_n=False)
    brute = _bellman(dist, samples, np.ones(40), n, 0, ())
    np.testing.assert_allclose(scen.action_values(0, empty, empty), brute, rtol=0, atol=1e-9)
    first = int(np.argmin(brute))
    history = ((first, bool(samples[0, first])),)
    vis = np.eye(5, dtype=bool)[first]
    brute2 = _bellman(dist, samples, np.ones(40), n, first + 1, history)
    np.testing.assert_allclose(
        scen.action_values(first + 1, vis, vis & samples[0]), brute2, rtol=0, atol=1e-9
    )


# ---------------------------------------------------------------- scenario DP = independent DP
@pytest.mark.parametrize(("c", "n"), [(6, 2), (7, 3)])
def test_scenarios_of_the_product_law_equal_the_independent_dp(c: int, n: int) -> None:
    rng = np.random.default_rng(c * 10 + n)
    dist = _euclid(rng, c)
    p = rng.uniform(0.05, 0.9, c)
    outcomes = _all_outcomes(c)
    w = _product(outcomes, p)
    nodes = np.arange(1, c + 1)
    for cond in (False, True):
        ind = optimal_policy_independent(dist, nodes, p, n, condition_on_at_least_n=cond)
        scen = optimal_policy_scenarios(dist, nodes, outcomes, n, w, condition_on_at_least_n=cond)
        assert scen.expected == pytest.approx(ind.expected, abs=1e-9)
        for _ in range(5):  # states reached on the way, from a scenario of the law
            vis = rng.random(c) < 0.5
            changed = vis & (rng.random(c) < p)
            if cond and changed.sum() + (~vis).sum() < n:
                continue
            node = int(rng.choice(nodes[vis])) if vis.any() else 0
            np.testing.assert_allclose(
                scen.action_values(node, vis, changed),
                ind.action_values(node, vis, int(changed.sum())),
                rtol=0,
                atol=1e-9,
            )


def test_the_dp_is_never_worse_than_a_fixed_sequence() -> None:
    """Unconditioned, a fixed sequence is one policy: its exact expected distance
    (:func:`expected_distance`) bounds the optimum from above."""
    rng = np.random.default_rng(5)
    dist = _euclid(rng, 7)
    p = rng.uniform(0.0, 0.8, 7)
    for n in (1, 2, 4):
        pol = optimal_policy_independent(dist, np.arange(1, 8), p, n, condition_on_at_least_n=False)
        seqs = np.array([rng.permutation(7) + 1 for _ in range(500)])
        fixed = expected_distance(dist, 0, seqs, np.r_[0.0, p], n)
        assert pol.expected <= fixed.min() + 1e-9


def test_tails_and_conditioning_edge_cases() -> None:
    p = np.array([0.2, 0.5, 0.0, 1.0])
    tail = at_least_tail(p, 3)
    assert tail.shape == (16, 4)
    assert tail[0b1111, 1] == pytest.approx(1.0) and tail[0b0100, 1] == 0.0
    assert tail[0b0011, 2] == pytest.approx(0.1)
    assert prob_at_least(p, 3) == pytest.approx(tail[-1, 3]) == pytest.approx(0.1)
    dist = _euclid(np.random.default_rng(0), 4)
    with pytest.raises(ValueError, match="probability 0"):
        optimal_policy_independent(dist, [1, 2, 3, 4], p, 4)
    with pytest.raises(ValueError, match="GB of arrays"):
        optimal_policy_independent(dist, [1, 2, 3, 4], p, 2, max_bytes=100)
    big = np.ones((22, 22))
    with pytest.raises(ValueError, match="at most 20 candidates"):
        optimal_policy_independent(big, np.arange(1, 22), np.full(21, 0.5), 1)
    scen = optimal_policy_scenarios(dist, [1, 2, 3, 4], [[1, 1, 0, 0], [1, 1, 0, 0]], 1)
    assert scen.bits.tolist() == [3] and scen.weights.tolist() == [1.0]  # merged
    with pytest.raises(ValueError, match="no scenario agrees"):
        scen.value(1, [True, False, False, False], [False, False, False, False])
    with pytest.raises(ValueError, match="at least 3 changes"):
        optimal_policy_scenarios(dist, [1, 2, 3, 4], [[1, 1, 0, 0]], 3)


# ---------------------------------------------------------------- Monte-Carlo
def _conditioned_draws(rng: np.random.Generator, p: np.ndarray, n: int, k: int) -> np.ndarray:
    """(k, C) independent outcomes with at least ``n`` changes (rejection)."""
    out = np.zeros((0, p.size), dtype=bool)
    while len(out) < k:
        draw = rng.random((4 * k, p.size)) < p
        out = np.concatenate([out, draw[draw.sum(axis=1) >= n]])
    return out[:k]


MC_PLANNERS = ("coverage", "vsg_true_prob", "expected_distance_true_prob", "random")


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_no_planner_beats_the_dp_in_expectation(seed: int) -> None:
    """On exact scenes (6-8 objects), outcomes drawn from the true probabilities conditioned
    on at least n changes (what the benchmark plays): the DP policy's mean matches its value
    within 3 standard errors, and no planner's mean lies 3 standard errors below it."""
    rng = np.random.default_rng(seed)
    ep = random_problem(rng, int(rng.integers(6, 9)), 2, structural_fraction=0.0)
    p = combine_change_probabilities(ep.true_probs, ep.problem.has_state)
    draws = _conditioned_draws(rng, p, 2, 250)
    means: dict[str, tuple[float, float]] = {}
    for name in ("bayes_optimal_true_prob", *MC_PLANNERS):
        planner = make_planner(name, tsp_config=FAST)
        metres = []
        for changed in draws:
            trace = simulate_on_matrix(planner, ep.problem, changed, true_probs=ep.true_probs)
            assert trace.success
            metres.append(trace.distance)
        means[name] = (float(np.mean(metres)), float(np.std(metres, ddof=1) / np.sqrt(len(metres))))
        if name == "bayes_optimal_true_prob":
            info = trace.info
            assert info["exact"] and info["conditioned"] and info["fallback"] is None
            value = info["expected_distance"]
    mean, se = means["bayes_optimal_true_prob"]
    assert abs(mean - value) <= 3 * se, (mean, value, se)
    for name in MC_PLANNERS:
        assert means[name][0] >= value - 3 * means[name][1], (name, means[name], value)


# ---------------------------------------------------------------- the planner
def test_the_planner_reads_the_state_from_the_observation() -> None:
    """The hand instance of four objects: the choice follows what the observation says was
    sensed, including objects the planner never chose (sensed on the way)."""
    dist = _line([0, 1, 2, -3, -3])
    problem = _problem(dist, 2, np.array([0.9, 0.9, 1.0, 1.0]))
    planner = make_planner("bayes_optimal")
    planner.reset(problem)
    assert planner.exact and planner.last_expected == pytest.approx(2.75)  # type: ignore[attr-defined]
    assert planner.next_target(Observation.initial(4)) == 0
    seen_a = np.array([True, False, False, False])
    assert planner.next_target(Observation(1, seen_a, seen_a.copy())) == 1
    assert planner.next_target(Observation(1, seen_a, np.zeros(4, bool))) == 2
    # A sensed from the start without driving there. Changed: one more from x=0, B (2 + .1 *
    # 5 = 2.5) before C (3); unchanged: two more, the pair C, D (3) before B (2 + 5)
    assert planner.next_target(Observation(0, seen_a, seen_a.copy())) == 1
    assert planner.last_expected == pytest.approx(2.5)  # type: ignore[attr-defined]
    assert planner.next_target(Observation(0, seen_a, np.zeros(4, bool))) == 2
    assert planner.last_expected == pytest.approx(3.0)  # type: ignore[attr-defined]
    # C sensed on the way and changed: one more; A (1 + .1 * (1 + .1 * 5) = 1.15) before D (3)
    seen_c = np.array([False, False, True, False])
    assert planner.next_target(Observation(0, seen_c, seen_c.copy())) == 0
    assert planner.last_expected == pytest.approx(1.15)  # type: ignore[attr-defined]


class _CoLocatedInspector(MatrixInspector):
    """Senses every object whose viewpoint is where the target's is (distance 0)."""

    def inspect(self, target: int) -> Inspection:
        leg = super().inspect(target)
        here = np.flatnonzero(self.distances[target + 1, 1:] == 0)
        others = [(int(j), bool(self.reported[j])) for j in here if j != target]
        return Inspection(leg.distance, ((target, bool(self.reported[target])), *others))


def test_an_episode_with_objects_sensed_on_the_way() -> None:
    dist = _line([0, 1, 2, -3, -3])
    problem = _problem(dist, 2, np.array([0.9, 0.9, 1.0, 1.0]))
    changed = np.array([False, True, True, True])
    plain = run_episode(make_planner("bayes_optimal"), problem, MatrixInspector(dist, changed))
    assert plain.order == [0, 2, 3] and plain.distance == pytest.approx(5.0)
    both = run_episode(make_planner("bayes_optimal"), problem, _CoLocatedInspector(dist, changed))
    assert both.order == [0, 2] and both.success and both.distance == pytest.approx(5.0)
    for outcome, order, metres in (([1, 1, 0, 1], [0, 1], 2.0), ([1, 0, 1, 1], [0, 1, 2], 7.0)):
        inspector = MatrixInspector(dist, np.array(outcome, dtype=bool))
        trace = run_episode(make_planner("bayes_optimal"), problem, inspector)
        assert trace.order == order and trace.distance == pytest.approx(metres)


def test_fallback_above_the_cap_is_named_and_can_be_refused() -> None:
    rng = np.random.default_rng(2)
    ep = random_problem(rng, 15, 2, structural_fraction=0.0)
    ours = make_planner("bayes_optimal_true_prob", tsp_config=FAST)
    trace = simulate_on_matrix(ours, ep.problem, ep.changed, true_probs=ep.true_probs)
    assert not ours.exact  # type: ignore[attr-defined]
    assert trace.info == {
        "exact": False,
        "fallback": "expected_distance",
        "conditioned": None,
        "expected_distance": None,
    }
    theirs = make_planner("expected_distance_true_prob", tsp_config=FAST)
    same = simulate_on_matrix(theirs, ep.problem, ep.changed, true_probs=ep.true_probs)
    assert trace.order == same.order and same.info == {}
    exact = make_planner("bayes_optimal_true_prob", max_candidates=15)
    trace = simulate_on_matrix(exact, ep.problem, ep.changed, true_probs=ep.true_probs)
    assert trace.info["exact"] and trace.info["expected_distance"] > 0
    strict = make_planner("bayes_optimal_true_prob", fallback=False)
    with pytest.raises(TooManyCandidatesError, match="15 candidates, more than max_candidates=14"):
        simulate_on_matrix(strict, ep.problem, ep.changed, true_probs=ep.true_probs)


def test_model_and_true_variants_and_impossible_conditioning() -> None:
    from vsg_sim.planners import planner_class

    assert not planner_class("bayes_optimal").reads_ground_truth
    assert planner_class("bayes_optimal_true_prob").display_name().endswith("*")
    dist = _line([0, 1, 2, -3])
    problem = _problem(dist, 3, np.array([0.5, 0.0, 0.5]))  # three changes cannot happen
    planner = make_planner("bayes_optimal")
    trace = simulate_on_matrix(planner, problem, np.array([True, False, True]))
    assert trace.info["exact"] and not trace.info["conditioned"]
    assert sorted(trace.order) == [0, 1, 2] and not trace.success  # covered everything
    uncond = make_planner("bayes_optimal", condition_on_at_least_n=False)
    other = replace(problem, n_changes=1)
    assert simulate_on_matrix(uncond, other, np.ones(3, bool)).info["conditioned"] is False


def test_the_joint_planner_plays_the_scenario_dp_and_survives_an_unseen_outcome() -> None:
    """``bayes_optimal_joint_true`` follows the scenario DP of its futures (a cascade: object 1
    changes exactly when object 0 does), reports that DP's value, and when the realised
    outcome is one no future shows, finishes on the independent DP of the futures' marginals
    and says so."""
    dist = _line([0.0, 4.0, 5.0, -1.0])  # the start, then objects at 4, 5 and -1
    futures = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 1], [0, 0, 0], [1, 1, 1]], dtype=bool)
    problem = replace(_problem(dist, 2, np.full(3, 0.5)), change_probs=None)
    policy = optimal_policy_scenarios(dist, np.arange(1, 4), futures, 2)
    for realised in futures[futures.sum(axis=1) >= 2]:
        planner = make_planner("bayes_optimal_joint_true", futures=futures, tsp_config=FAST)
        trace = simulate_on_matrix(planner, problem, realised)
        visited, node = np.zeros(3, dtype=bool), 0
        for target in trace.order:  # every move is the scenario policy's
            assert target == policy.next_candidate(node, visited, realised & visited)
            visited[target], node = True, target + 1
        assert trace.success and trace.info["exact"] and not trace.info["belief_emptied"]
        assert trace.info["expected_distance"] == pytest.approx(policy.expected)
        assert trace.info["futures"] == 5
    # the cascade makes the joint optimum shorter than the independent one on the marginals
    assert trace.info["expected_distance"] < trace.info["independent_expected_distance"]
    unseen = np.array([False, True, True])  # 1 without 0: no future shows it
    planner = make_planner("bayes_optimal_joint_true", futures=futures, tsp_config=FAST)
    trace = simulate_on_matrix(planner, problem, unseen)
    assert trace.success and trace.info["belief_emptied"]
    with pytest.raises(ValueError, match="needs futures"):
        make_planner("bayes_optimal_joint_true")
    with pytest.raises(ValueError, match="futures cover 2 objects"):
        make_planner("bayes_optimal_joint_true", futures=futures[:, :2]).reset(problem)
