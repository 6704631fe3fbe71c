"""TSP solvers: exactness against brute force, agreement, golden instances, validation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from vsg_sim.planners.tsp import (
    COST_SCALE,
    TspConfig,
    improve_path,
    path_length,
    solve_k_of_open_path,
    solve_open_path,
    to_integer_costs,
)

DETERMINISTIC = TspConfig(method="ortools", deterministic=True, solution_limit=20)


def _euclid(rng: np.random.Generator, k: int, asym: bool = False) -> np.ndarray:
    pts = rng.uniform(0, 10, (k + 1, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    if asym:
        d = d + rng.uniform(0, 2, d.shape)
    return d


def _brute(cost: np.ndarray, targets: list[int], k: int | None = None) -> int:
    k = len(targets) if k is None else k
    best = None
    for perm in itertools.permutations(targets, k):
        nodes = [0, *perm]
        c = int(cost[nodes[:-1], nodes[1:]].sum())
        best = c if best is None else min(best, c)
    assert best is not None
    return best


@pytest.mark.parametrize("seed", range(12))
def test_dp_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 8))
    d = _euclid(rng, k, asym=seed % 2 == 1)
    res = solve_open_path(d, 0, np.arange(1, k + 1), TspConfig(method="dp"))
    assert res.optimal and res.method == "dp"
    assert sorted(res.order) == list(range(1, k + 1))
    assert res.cost == _brute(to_integer_costs(d), list(range(1, k + 1)))
    assert res.length_m == pytest.approx(path_length(d, 0, res.order))


@pytest.mark.parametrize("seed", range(6))
def test_ortools_and_heuristic_agree_with_dp_on_small(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    k = int(rng.integers(5, 10))
    d = _euclid(rng, k)
    tg = np.arange(1, k + 1)
    exact = solve_open_path(d, 0, tg, TspConfig(method="dp")).cost
    assert solve_open_path(d, 0, tg, DETERMINISTIC).cost == exact
    heur = TspConfig(method="heuristic", deterministic=True, ils_iterations=20)
    assert solve_open_path(d, 0, tg, heur).cost == exact


def test_deterministic_modes_repeat() -> None:
    d = _euclid(np.random.default_rng(5), 25)
    tg = np.arange(1, 26)
    for cfg in (DETERMINISTIC, TspConfig(method="heuristic", deterministic=True)):
        assert solve_open_path(d, 0, tg, cfg).order == solve_open_path(d, 0, tg, cfg).order


def test_golden_line_and_circle() -> None:
    # points on a line, start at the left end: the optimum visits them left to right
    x = np.array([0.0, 5.0, 1.0, 3.0, 2.0, 4.0, 7.0, 6.0])
    d = np.abs(x[:, None] - x[None])
    for cfg in (TspConfig(method="dp"), DETERMINISTIC, TspConfig(method="heuristic")):
        res = solve_open_path(d, 0, np.arange(1, 8), cfg)
        assert res.order == (2, 4, 3, 5, 1, 7, 6)
        assert res.cost == 7 * COST_SCALE
    # 20 points on a circle, start on it: optimum walks around, length = 19 chords
    ang = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    pts = np.stack([np.cos(ang), np.sin(ang)], 1) * 5
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    chord = 2 * 5 * np.sin(np.pi / 20)
    for cfg in (DETERMINISTIC, TspConfig(method="heuristic", deterministic=True)):
        res = solve_open_path(d, 0, np.arange(1, 20), cfg)
        assert res.length_m == pytest.approx(19 * chord, rel=1e-6)


def test_subset_targets_and_trivial_cases() -> None:
    d = _euclid(np.random.default_rng(3), 9)
    res = solve_open_path(d, 4, [1, 7, 2, 9], TspConfig(method="dp"))
    assert sorted(res.order) == [1, 2, 7, 9]
    assert solve_open_path(d, 0, []).order == ()
    assert solve_open_path(d, 0, [3]).order == (3,)
    two = solve_open_path(d, 0, [3, 5])
    assert two.optimal and two.cost == min(
        _brute(to_integer_costs(d), [3, 5]), _brute(to_integer_costs(d), [5, 3])
    )


@pytest.mark.parametrize("seed", range(8))
def test_k_of_path_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    m = int(rng.integers(4, 8))
    k = int(rng.integers(1, m))
    d = _euclid(rng, m)
    cost = to_integer_costs(d)
    best = _brute(cost, list(range(1, m + 1)), k)
    exact = solve_k_of_open_path(d, 0, np.arange(1, m + 1), k)
    assert exact.optimal and exact.cost == best and len(exact.order) == k
    heur = solve_k_of_open_path(d, 0, np.arange(1, m + 1), k, exact_max_targets=0)
    assert heur.cost >= best and len(set(heur.order)) == k


def test_improve_path_never_worse() -> None:
    rng = np.random.default_rng(9)
    d = _euclid(rng, 30, asym=True)
    cost = to_integer_costs(d)
    start = rng.permutation(30) + 1
    better = improve_path(cost, start)
    assert sorted(better.tolist()) == list(range(1, 31))
    assert path_length(cost, 0, better) <= path_length(cost, 0, start)
    with pytest.raises(ValueError, match="permutation"):
        improve_path(cost, start[:-1])


@pytest.mark.parametrize(
    ("dist", "start", "targets", "match"),
    [
        (np.zeros((3, 4)), 0, [1], "square"),
        (np.array([[0, np.inf], [1, 0]]), 0, [1], "non-finite"),
        (np.array([[0, -1.0], [1, 0]]), 0, [1], "negative"),
        (np.zeros((3, 3)), 5, [1], "start"),
        (np.zeros((3, 3)), 0, [1, 3], r"\[0, 3\)"),
        (np.zeros((3, 3)), 0, [1, 1], "duplicates"),
        (np.zeros((3, 3)), 0, [0, 1], "start node"),
        (np.zeros((3, 3)), 0, [0.5], "integer"),
    ],
)
def test_input_validation(dist: np.ndarray, start: int, targets: list, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        solve_open_path(dist, start, targets)


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="method"):
        TspConfig(method="lkh")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="time_limit_s"):
        TspConfig(time_limit_s=0)
    with pytest.raises(ValueError, match="exact_max_targets"):
        TspConfig(exact_max_targets=40)
    d = _euclid(np.random.default_rng(0), 20)
    with pytest.raises(ValueError, match="DP"):
        solve_open_path(d, 0, np.arange(1, 21), TspConfig(method="dp"))
    with pytest.raises(ValueError, match="k must"):
        solve_k_of_open_path(d, 0, [1, 2], -1)
    with pytest.raises(ValueError, match="first_solution"):
        TspConfig(first_solution="sweep")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="local_search"):
        TspConfig(local_search="tabu")  # type: ignore[arg-type]


def test_deterministic_auto_uses_ortools_above_the_dp() -> None:
    """The benchmark's setting: OR-Tools descent, then seeded kicks; never worse than the
    nearest-neighbour start polished alone, and the same tour every time."""
    rng = np.random.default_rng(11)
    for k in (16, 30):
        d = _euclid(rng, k)
        tg = np.arange(1, k + 1)
        cfg = TspConfig(deterministic=True, seed=3)
        res = solve_open_path(d, 0, tg, cfg)
        assert res.method == "ortools+ils" and sorted(res.order) == list(range(1, k + 1))
        assert solve_open_path(d, 0, tg, cfg).order == res.order
        no_kicks = TspConfig(method="heuristic", deterministic=True, ils_iterations=0)
        assert res.cost <= solve_open_path(d, 0, tg, no_kicks).cost
        bare = solve_open_path(d, 0, tg, TspConfig(deterministic=True, polish=False))
        assert bare.method == "ortools" and res.cost <= bare.cost
