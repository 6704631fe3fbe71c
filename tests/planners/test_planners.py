"""Planner contract: at most one visit per object, stop at n, oracle is a lower bound, registry."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vsg_sim.planners import (
    Need,
    Observation,
    Planner,
    PlanningProblem,
    RealisedChanges,
    UnknownPlannerError,
    available_planners,
    combine_change_probabilities,
    make_planner,
    planner_class,
    prepare_planner,
    register_planner,
    simulate_on_matrix,
)
from vsg_sim.planners.expected import expected_distance
from vsg_sim.planners.synthetic import random_problem
from vsg_sim.planners.tsp import TspConfig

FAST = TspConfig(deterministic=True, solution_limit=10)
CLASS_RATES = np.full((20, 3), 0.1)


def _make(name: str, ep=None):  # type: ignore[no-untyped-def]
    kw: dict = {"tsp_config": FAST}
    if name == "bayes_optimal_joint_true":  # futures of the episode's (independent) law
        p = combine_change_probabilities(ep.true_probs, ep.problem.has_state)
        kw["futures"] = np.random.default_rng(5).random((64, p.size)) < p[None, :]
    if name == "class_prior":
        kw["class_rates"] = CLASS_RATES
    if name == "adaptive_activity":
        kw["activity_weights"] = np.exp(-0.5 * np.linspace(-2, 2, 9) ** 2)
    if name in ("adaptive_sighted", "lookahead_sighted"):
        kw["detection_by_sight"] = {"bins": [0, 1, 5], "rate": [0.2, 0.7, 0.95]}
    if name == "set_ppo":  # no shipped checkpoint: an untrained network (seeded) plays
        import torch

        from vsg_sim.envs.observation import flat_feature_names
        from vsg_sim.rl.set_policy import SetPointerNetwork, SetPolicyConfig

        torch.manual_seed(0)
        config = SetPolicyConfig(len(flat_feature_names(True)), hidden=16, layers=1)
        kw["network"] = SetPointerNetwork(config)
    return make_planner(name, **kw)


def _episodes(count: int, n_objects: int = 18) -> list:
    """Random problems, each with a random line of sight per object (the sighted planners
    read it; the others ignore it)."""
    rng = np.random.default_rng(123)
    out = []
    for _ in range(count):
        ep = random_problem(rng, n_objects, int(rng.integers(1, 5)), prob_noise=0.5)
        los = np.random.default_rng(len(out)).integers(0, 8, n_objects)
        out.append(replace(ep, problem=replace(ep.problem, line_of_sight=los)))
    return out


@pytest.mark.parametrize("name", available_planners())
def test_each_object_once_and_stop_at_n(name: str) -> None:
    for ep in _episodes(6):
        res = simulate_on_matrix(_make(name, ep), ep.problem, ep.changed, true_probs=ep.true_probs)
        assert len(set(res.order)) == len(res.order)
        assert not ep.problem.structural[list(res.order)].any()
        changed = ep.changed[list(res.order)]
        n = ep.problem.n_changes
        assert res.n_found == int(changed.sum()) == len(res.distance_to_change)
        if res.success:  # stops exactly at the n-th change
            assert changed[-1] and res.n_found == n
            assert res.distance == pytest.approx(res.distance_to_change[-1])
        elif name != "oracle":  # gave up only after covering every candidate
            assert len(res.order) == ep.problem.candidates.size
        assert res.distance_to_change == sorted(res.distance_to_change)


def test_oracle_is_never_longer() -> None:
    names = [n for n in available_planners() if n != "oracle"]
    checked = 0
    for ep in _episodes(12, n_objects=16):
        if ep.changed.sum() < ep.problem.n_changes:
            continue
        oracle = make_planner("oracle")
        best = simulate_on_matrix(oracle, ep.problem, ep.changed)
        assert oracle.optimal and best.success
        for name in names:
            other = simulate_on_matrix(
                _make(name, ep), ep.problem, ep.changed, true_probs=ep.true_probs
            )
            assert best.distance <= other.distance + 1e-6, name
        checked += 1
    assert checked >= 5


def test_vsg_visits_top_n_plus_3_first() -> None:
    rng = np.random.default_rng(7)
    ep = random_problem(rng, 20, 2, structural_fraction=0.0)
    p = combine_change_probabilities(ep.problem.change_probs, ep.problem.has_state)
    none_changed = np.zeros(20, dtype=bool)
    res = simulate_on_matrix(_make("vsg"), ep.problem, none_changed)
    top5 = set(np.argsort(-p, kind="stable")[:5].tolist())
    assert set(res.order[:5]) == top5 and len(res.order) == 20


def test_ground_truth_access_is_explicit() -> None:
    ep = _episodes(1)[0]
    realised = RealisedChanges(ep.changed)
    with pytest.raises(PermissionError, match="does not read the realised changes"):
        make_planner("vsg").reset(ep.problem, realised)
    with pytest.raises(ValueError, match="pass realised="):
        make_planner("oracle").reset(ep.problem)
    bare = replace(ep.problem, change_probs=None)
    with pytest.raises(ValueError, match=r"true_probabilities.*real data"):
        make_planner("vsg_true_prob").reset(bare)
    with pytest.raises(ValueError, match="true_probabilities"):
        make_planner("expected_distance_true_prob").reset(bare)
    readers = {n for n in available_planners() if planner_class(n).reads_ground_truth}
    assert readers == {
        "oracle",
        "vsg_true_prob",
        "expected_distance_true_prob",
        "bayes_optimal_true_prob",
        "bayes_optimal_joint_true",
    }
    assert set(available_planners(include_ground_truth=False)).isdisjoint(readers)


def test_needs_are_met_from_the_supply() -> None:
    """prepare_planner gives each planner what its class declares, and only that."""
    ep = _episodes(1)[0]
    supply = {
        Need.MODEL_PROBABILITIES: ep.problem.change_probs,
        Need.TRUE_PROBABILITIES: ep.true_probs,
        Need.REALISED_CHANGES: ep.changed,
        Need.CLASS_RATES: CLASS_RATES,
        Need.ACTIVITY_PRIOR: np.ones(9),
        Need.POLICY: None,
    }
    planner, problem, realised = prepare_planner("vsg_true_prob", ep.problem, supply.__getitem__)
    np.testing.assert_array_equal(problem.change_probs, ep.true_probs)
    assert realised is None
    planner, problem, realised = prepare_planner("oracle", ep.problem, supply.__getitem__)
    assert problem.change_probs is None and realised is not None
    np.testing.assert_array_equal(realised.changed, ep.changed)
    planner, problem, _ = prepare_planner("class_prior", ep.problem, supply.__getitem__)
    assert problem.change_probs is None and planner.class_rates is CLASS_RATES  # type: ignore[attr-defined]
    missing = {**supply, Need.TRUE_PROBABILITIES: None}
    with pytest.raises(ValueError, match="needs true_probabilities, which this run does not have"):
        prepare_planner("expected_distance_true_prob", ep.problem, missing.__getitem__)


class _NearestPlanner(Planner):
    """The worked example of the docs: the nearest unvisited object, no needs."""

    name = "nearest_test"
    label = "nearest first"
    colour = "#123456"

    def __init__(self, tsp_config: object = None) -> None:
        super().__init__()

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        pass

    def _next_target(self, observation: Observation) -> int | None:
        left = np.flatnonzero(~observation.visited & ~self.problem.structural)
        if left.size == 0:
            return None
        d = self.problem.distances[observation.current_node, left + 1]
        return int(left[np.argmin(d)])


def test_a_new_planner_is_one_class_and_one_registration() -> None:
    from vsg_sim.planners import PLANNERS, planner_colour

    register_planner(_NearestPlanner)
    try:
        assert register_planner(_NearestPlanner) is _NearestPlanner  # again: a no-op
        assert planner_colour("nearest_test") == "#123456"
        ep = _episodes(1)[0]
        res = simulate_on_matrix(make_planner("nearest_test"), ep.problem, ep.changed)
        assert len(set(res.order)) == len(res.order) >= 1
        with pytest.raises(ValueError, match="taken"):
            register_planner("somewhere:Else", name="nearest_test")
    finally:
        PLANNERS.pop("nearest_test")


def test_registry_errors() -> None:
    with pytest.raises(UnknownPlannerError, match=r"Did you mean 'coverage'.*Known planners:"):
        make_planner("coverag")
    with pytest.raises(
        UnknownPlannerError,
        match="Known planners: adaptive, adaptive_activity, adaptive_sighted, bayes_optimal",
    ):
        make_planner("zzz")
    with pytest.raises(TypeError, match="planner 'coverage'"):
        make_planner("coverage", bogus=1)


def test_planner_needs_predictions_and_reset() -> None:
    ep = _episodes(1)[0]
    bare = PlanningProblem(
        ep.problem.instance_ids,
        ep.problem.class_ids,
        ep.problem.centroids,
        ep.problem.structural,
        ep.problem.distances,
        2,
    )
    with pytest.raises(ValueError, match="change_probs"):
        make_planner("vsg").reset(bare)
    with pytest.raises(RuntimeError, match="reset"):
        make_planner("coverage").next_target(Observation.initial(3))


def test_problem_validation() -> None:
    ep = _episodes(1)[0]
    p = ep.problem
    n = p.n_objects
    good = dict(
        instance_ids=p.instance_ids,
        class_ids=p.class_ids,
        centroids=p.centroids,
        structural=p.structural,
        distances=p.distances,
        n_changes=2,
    )
    bad_cases = [
        ({"distances": p.distances[:-1, :-1]}, "N\\+1"),
        ({"n_changes": 0}, "n_changes"),
        ({"change_probs": np.full((n, 3), 1.5)}, "probabilities"),
        ({"change_probs": np.zeros((n, 2))}, "shape"),
        ({"structural": np.zeros(n + 1, bool)}, "structural"),
        ({"centroids": np.zeros((n, 2))}, "centroids"),
        ({"instance_ids": np.zeros(n, int)}, "unique"),
    ]
    for change, match in bad_cases:
        with pytest.raises(ValueError, match=match):
            PlanningProblem(**{**good, **change})
    with pytest.raises(TypeError, match="Generator"):
        PlanningProblem(**good, rng=np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="not visited"):
        Observation(0, np.zeros(3, bool), np.array([True, False, False]))


def test_expected_distance_matches_monte_carlo() -> None:
    rng = np.random.default_rng(1)
    ep = random_problem(rng, 10, 2, structural_fraction=0.0)
    d = ep.problem.distances
    p = np.concatenate([[0.0], combine_change_probabilities(ep.problem.change_probs)])
    seq = rng.permutation(10) + 1
    exact = expected_distance(d, 0, seq[None], p, 2)[0]
    draws = rng.random((20000, 10)) < p[seq]
    legs = d[np.concatenate([[0], seq[:-1]]), seq]
    cum = np.cumsum(legs)
    found = np.cumsum(draws, axis=1)
    hit = found >= 2
    stop = np.where(hit.any(1), cum[np.argmax(hit, axis=1)], cum[-1])
    assert exact == pytest.approx(stop.mean(), rel=0.03)


def test_combine_probabilities_formula() -> None:
    probs = np.array([[0.5, 0.5, 0.5], [0.5, 0.0, 0.0]])
    out = combine_change_probabilities(probs, np.array([True, False]))
    assert out == pytest.approx([0.875, 0.0])
