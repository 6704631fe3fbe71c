"""Open-path travelling-salesman solvers on a driving-distance matrix.

This is the only module of the project that imports OR-Tools.

Problem
-------
Given a square distance matrix ``dist`` (metres, shape ``(M, M)``), a start node ``start`` and a
set of target nodes ``targets`` (indices into ``dist``), find an order of the targets that
minimises the length of the *open* path ``start -> t_1 -> ... -> t_k`` (the robot does not return).
Asymmetric matrices are supported everywhere.

Integer costs
-------------
Both the exact DP and OR-Tools work on integer costs: metres are rounded to integer
**millimetres** (:data:`COST_SCALE` = 1000 per metre, ``np.rint``). The rounding error is at most
0.5 mm per edge. :class:`TspResult` reports the integer cost *and* the length recomputed on the
original float matrix.

Methods (``TspConfig.method``)
------------------------------
``"auto"``       exact Held-Karp DP for ``k <= exact_max_targets`` (default 12), otherwise
                 ``"ortools"``.
``"dp"``         exact Held-Karp DP (numpy-vectorised over subset layers), ``O(2^k k^2)`` time,
                 ``O(2^k k)`` memory; refused above :data:`DP_HARD_LIMIT` targets.
``"ortools"``    OR-Tools routing (one vehicle, dummy end node with zero-cost incoming arcs,
                 only the TSP local-search operators: relocate, exchange, cross, 2-opt, Or-opt,
                 Lin-Kernighan). First solution ``first_solution`` (default ``SAVINGS``), then
                 either ``GUIDED_LOCAL_SEARCH`` under ``time_limit_s`` or, with
                 ``deterministic``, a search stopped after ``solution_limit`` solutions (default
                 1: the first solution itself; greedy descent or GLS above); then the numpy
                 polish: 2-opt / Or-opt (:func:`improve_path`), and in deterministic mode, from
                 the better of that tour and a nearest-neighbour tour, ``ils_iterations``
                 seeded double-bridge kicks of the iterated local search.
``"heuristic"``  no OR-Tools: nearest neighbour, then :func:`improve_path`, then seeded
                 iterated local search (local double-bridge kicks) for ``ils_iterations``
                 rounds or until ``time_limit_s`` (whichever first; the time limit is ignored
                 when ``deterministic``).

Determinism
-----------
GLS never stops on its own, so the time-limited ``"ortools"`` needs a wall-clock limit and
its result depends on machine speed. ``TspConfig(deterministic=True)`` uses no clock: OR-Tools
stops after ``solution_limit`` solutions (one thread; the routing solver is single-threaded)
and the polish runs a fixed number of seeded kicks, so the same inputs give the same tour on
every run of the same OR-Tools version. Measured (``benchmarks/bench_tsp.py``, 50 targets): GLS
spends about 2 ms per solution, so a solution limit that fits a 50 ms budget stops it far from
the optimum (about 2% median gap at 50 solutions); greedy descent stops at a 3% gap after
13 ms; the SAVINGS first solution polished by the kicks is within a fraction of a percent in
about 40 ms, which is the default. DP is always deterministic, ``"heuristic"`` is
deterministic when ``deterministic`` is set (iteration count only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.local_search import (
    INF,
    greedy_k,
    heuristic,
    improve_path,
    iterated_local_search,
    k_of_local_search,
    nearest_neighbour,
    with_dummy_end,
)

__all__ = [
    "COST_SCALE",
    "DP_HARD_LIMIT",
    "TspConfig",
    "TspResult",
    "improve_path",
    "path_length",
    "solve_k_of_open_path",
    "solve_open_path",
    "to_integer_costs",
    "validate_distance_matrix",
]

COST_SCALE: int = 1000
"""Integer cost units per metre (millimetres)."""

DP_HARD_LIMIT: int = 18
"""Largest target count the exact DP accepts (``2^18 * 18`` states, about 40 MB)."""

_INF = INF
_MAX_COST: int = 2**40  # per-edge cap (about 1.1e9 km), keeps DP sums far from int64 overflow

Method = Literal["auto", "dp", "ortools", "heuristic"]
_METHODS: tuple[str, ...] = ("auto", "dp", "ortools", "heuristic")
FirstSolution = Literal["savings", "path_cheapest_arc", "christofides"]
LocalSearch = Literal["auto", "descent", "gls"]
_FIRST_SOLUTIONS: tuple[str, ...] = ("savings", "path_cheapest_arc", "christofides")
_LOCAL_SEARCHES: tuple[str, ...] = ("auto", "descent", "gls")
#: The OR-Tools local-search operators that make sense for one open path (the others are for
#: pickup-and-delivery, optional visits and multiple vehicles, and only cost time).
_TSP_OPERATORS = frozenset(
    {"use_relocate", "use_exchange", "use_cross", "use_two_opt", "use_or_opt", "use_lin_kernighan"}
)


@dataclass(frozen=True)
class TspConfig:
    """Solver settings (one source of defaults).

    Attributes:
        method: ``"auto"``, ``"dp"``, ``"ortools"`` or ``"heuristic"`` (see the module docstring).
        exact_max_targets: ``"auto"`` uses the exact DP up to this many targets.
        time_limit_s: wall-clock budget of guided local search (``"ortools"``) or of the kicks
            (``"heuristic"``), seconds; unused when ``deterministic``.
        deterministic: reproducible tours, no clock: ``"ortools"`` stops after
            ``solution_limit`` solutions and polishes with ``ils_iterations`` kicks,
            ``"heuristic"`` runs ``ils_iterations`` kicks.
        solution_limit: OR-Tools solutions in deterministic mode (1: the first solution).
        first_solution: OR-Tools first-solution strategy.
        local_search: OR-Tools search after the first solution: ``"descent"`` (greedy descent
            to a local optimum), ``"gls"`` (guided local search: under ``time_limit_s``, or
            ``solution_limit`` solutions when ``deterministic``), ``"auto"`` (descent when
            ``deterministic``, else GLS).
        polish: run the numpy polish after OR-Tools.
        ils_iterations: double-bridge kicks of the iterated local search (``"heuristic"``, and
            the polish of deterministic ``"ortools"``).
        seed: seed of the kicks.
    """

    method: Method = "auto"
    exact_max_targets: int = 12
    time_limit_s: float = 0.04
    deterministic: bool = False
    solution_limit: int = 1
    first_solution: FirstSolution = "savings"
    local_search: LocalSearch = "auto"
    polish: bool = True
    ils_iterations: int = 60
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"TspConfig.method must be one of {_METHODS}, got {self.method!r}")
        if not 0 <= self.exact_max_targets <= DP_HARD_LIMIT:
            raise ValueError(
                f"TspConfig.exact_max_targets must be in [0, {DP_HARD_LIMIT}], "
                f"got {self.exact_max_targets}"
            )
        if not (np.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise ValueError(f"TspConfig.time_limit_s must be > 0, got {self.time_limit_s}")
        if self.first_solution not in _FIRST_SOLUTIONS:
            raise ValueError(
                f"TspConfig.first_solution must be one of {_FIRST_SOLUTIONS}, "
                f"got {self.first_solution!r}"
            )
        if self.local_search not in _LOCAL_SEARCHES:
            raise ValueError(
                f"TspConfig.local_search must be one of {_LOCAL_SEARCHES}, got {self.local_search!r}"
            )
        if self.solution_limit < 1:
            raise ValueError(f"TspConfig.solution_limit must be >= 1, got {self.solution_limit}")
        if self.ils_iterations < 0:
            raise ValueError(f"TspConfig.ils_iterations must be >= 0, got {self.ils_iterations}")


@dataclass(frozen=True)
class TspResult:
    """An open path from ``start`` over (a subset of) the targets.

    Attributes:
        order: visiting order, node indices into the distance matrix (``start`` excluded).
        cost: integer path cost in :data:`COST_SCALE` units (millimetres).
        length_m: path length recomputed on the float matrix, metres.
        method: ``"trivial"``, ``"dp"``, ``"ortools"``, ``"ortools+polish"``,
            ``"ortools+ils"`` (deterministic polish with kicks), ``"heuristic"``.
        optimal: True when the order is provably optimal (DP, or at most 2 targets).
    """

    order: tuple[int, ...]
    cost: int
    length_m: float
    method: str
    optimal: bool


# --------------------------------------------------------------------------------- validation
def validate_distance_matrix(dist: ArrayLike, name: str = "dist") -> NDArray[np.float64]:
    """Return ``dist`` as a float64 ``(M, M)`` array, or raise ``ValueError`` saying what is wrong.

    The matrix must be 2-D, square, finite and non-negative. The diagonal is ignored.
    """
    arr = np.asarray(dist, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a square (M, M) matrix, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} is empty; it needs at least the start node")
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ValueError(
            f"{name} has {int(bad.sum())} non-finite entries, first at [{i}, {j}] = {arr[i, j]}; "
            "unreachable viewpoints must be removed from the problem, not given infinite distance"
        )
    if (arr < 0).any():
        i, j = np.argwhere(arr < 0)[0]
        raise ValueError(f"{name} has negative entries, first at [{i}, {j}] = {arr[i, j]}")
    if arr.max(initial=0.0) * COST_SCALE > _MAX_COST:
        raise ValueError(f"{name} has entries above {_MAX_COST / COST_SCALE:.3g} m")
    return arr


def _validate_nodes(n_nodes: int, start: int, targets: ArrayLike) -> tuple[int, NDArray[np.int64]]:
    start_i = int(start)
    if start_i != start or not 0 <= start_i < n_nodes:
        raise ValueError(f"start must be a node index in [0, {n_nodes}), got {start!r}")
    tg = np.asarray(targets)
    if tg.size == 0:
        return start_i, np.zeros(0, dtype=np.int64)
    if tg.ndim != 1 or not np.issubdtype(tg.dtype, np.integer):
        raise ValueError(f"targets must be a 1-D array of integer node indices, got {tg!r}")
    tg = tg.astype(np.int64)
    if tg.min() < 0 or tg.max() >= n_nodes:
        raise ValueError(f"targets must be node indices in [0, {n_nodes}), got {tg.tolist()}")
    if np.unique(tg).size != tg.size:
        raise ValueError(f"targets contain duplicates: {tg.tolist()}")
    if (tg == start_i).any():
        raise ValueError(f"targets must not contain the start node {start_i}")
    return start_i, tg


def to_integer_costs(dist: ArrayLike) -> NDArray[np.int64]:
    """Metres to integer millimetres, ``np.rint(dist * COST_SCALE)``, shape preserved."""
    arr = validate_distance_matrix(dist)
    return np.rint(arr * COST_SCALE).astype(np.int64)


def path_length(dist: ArrayLike, start: int, order: ArrayLike) -> float:
    """Length of the open path ``start -> order[0] -> ...`` on ``dist`` (same units as ``dist``)."""
    arr = np.asarray(dist)
    nodes = np.concatenate([[int(start)], np.asarray(order, dtype=np.int64)]).astype(np.int64)
    return float(arr[nodes[:-1], nodes[1:]].sum()) if nodes.size > 1 else 0.0


# ---------------------------------------------------------------------------------- exact DP
def _held_karp(
    cost: NDArray[np.int64], max_layer: int | None = None
) -> tuple[NDArray[np.int64], NDArray[np.int8], NDArray[np.int64]]:
    """Held-Karp tables for open paths from node 0 over nodes ``1..k`` of ``cost`` ``(k+1, k+1)``.

    Returns ``dp`` ``(2^k, k)`` (cheapest path from 0 visiting exactly ``mask``, ending at ``j``),
    ``parent`` ``(2^k, k)`` (the previous target, -1 at the first) and the popcount of every mask.
    Only layers with ``popcount <= max_layer`` are filled.
    """
    k = cost.shape[0] - 1
    n_masks = 1 << k
    max_layer = k if max_layer is None else max_layer
    masks = np.arange(n_masks, dtype=np.int64)
    popcount = np.zeros(n_masks, dtype=np.int64)
    for b in range(k):
        popcount += (masks >> b) & 1
    dp = np.full((n_masks, k), _INF, dtype=np.int64)
    parent = np.full((n_masks, k), -1, dtype=np.int8)
    bits = np.int64(1) << np.arange(k, dtype=np.int64)
    dp[bits, np.arange(k)] = cost[0, 1:]
    inner_t = cost[1:, 1:].T  # [j, i] = cost i -> j
    order = np.argsort(popcount, kind="stable")
    bounds = np.searchsorted(popcount[order], np.arange(k + 2))
    for size in range(2, max_layer + 1):
        layer = order[bounds[size] : bounds[size + 1]]  # (m,) masks with `size` bits
        has_j = ((layer[:, None] >> np.arange(k)) & 1).astype(bool)  # (m, k)
        prev = layer[:, None] ^ bits[None, :]  # (m, k): mask without j
        cand = dp[prev] + inner_t[None, :, :]  # (m, j, i)
        best_i = np.argmin(cand, axis=2)  # (m, k)
        best = np.take_along_axis(cand, best_i[:, :, None], axis=2)[:, :, 0]
        best = np.where(has_j, np.minimum(best, _INF), _INF)
        dp[layer] = best
        parent[layer] = np.where(has_j, best_i, -1).astype(np.int8)
    return dp, parent, popcount


def _backtrack(parent: NDArray[np.int8], mask: int, last: int) -> list[int]:
    seq: list[int] = []
    j = last
    while j >= 0:
        seq.append(j)
        prev = int(parent[mask, j])
        mask ^= 1 << j
        j = prev
    return seq[::-1]


# ------------------------------------------------------------------------------------ OR-Tools
def _ortools_path(
    cost: NDArray[np.int64],
    config: TspConfig,
) -> NDArray[np.int64]:
    """OR-Tools routing on ``cost`` ``(k+1, k+1)`` from node 0; returns target positions ``1..k``."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    from ortools.util import optional_boolean_pb2

    k = cost.shape[0] - 1
    ext = with_dummy_end(cost)
    manager = pywrapcp.RoutingIndexManager(k + 2, 1, [0], [k + 1])
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(ext.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = getattr(
        routing_enums_pb2.FirstSolutionStrategy, config.first_solution.upper()
    )
    operators = params.local_search_operators
    for op in operators.DESCRIPTOR.fields:
        setattr(
            operators,
            op.name,
            optional_boolean_pb2.BOOL_TRUE
            if op.name in _TSP_OPERATORS
            else optional_boolean_pb2.BOOL_FALSE,
        )
    heuristics = routing_enums_pb2.LocalSearchMetaheuristic
    search = config.local_search
    if search == "auto":
        search = "descent" if config.deterministic else "gls"
    # greedy descent stops at its first local optimum: a budget that needs no clock
    params.local_search_metaheuristic = (
        heuristics.GREEDY_DESCENT if search == "descent" else heuristics.GUIDED_LOCAL_SEARCH
    )
    if config.deterministic:
        params.solution_limit = config.solution_limit
    else:
        params.time_limit.FromMicroseconds(max(1, int(config.time_limit_s * 1e6)))
    solution = routing.SolveWithParameters(params)
    if solution is None:
        raise RuntimeError(
            "OR-Tools found no open path; raise TspConfig.time_limit_s or solution_limit"
        )
    out: list[int] = []
    index = solution.Value(routing.NextVar(routing.Start(0)))
    while not routing.IsEnd(index):
        out.append(manager.IndexToNode(index))
        index = solution.Value(routing.NextVar(index))
    return np.asarray(out, dtype=np.int64)


# ------------------------------------------------------------------------------------ public
def _finish(
    dist: NDArray[np.float64],
    cost_full: NDArray[np.int64],
    start: int,
    nodes: NDArray[np.int64],
    method: str,
    optimal: bool,
) -> TspResult:
    order = tuple(int(x) for x in nodes)
    full = np.concatenate([[start], nodes]).astype(np.int64)
    cost = int(cost_full[full[:-1], full[1:]].sum()) if full.size > 1 else 0
    return TspResult(order, cost, path_length(dist, start, nodes), method, optimal)


def solve_open_path(
    dist: ArrayLike,
    start: int,
    targets: ArrayLike,
    config: TspConfig | None = None,
) -> TspResult:
    """Shortest open path from ``start`` through every node of ``targets``.

    Args:
        dist: distance matrix ``(M, M)``, metres; square, finite, non-negative (may be asymmetric).
        start: start node index in ``[0, M)``.
        targets: distinct node indices ``(k,)``, none equal to ``start``.
        config: solver settings; defaults to ``TspConfig()``.

    Returns:
        :class:`TspResult` whose ``order`` is a permutation of ``targets``.

    Raises:
        ValueError: bad matrix, bad indices, or ``method="dp"`` above :data:`DP_HARD_LIMIT`.
    """
    cfg = config or TspConfig()
    arr = validate_distance_matrix(dist)
    start_i, tg = _validate_nodes(arr.shape[0], start, targets)
    k = tg.size
    cost_full = np.rint(arr * COST_SCALE).astype(np.int64)
    if k <= 2:
        if k == 2:
            a, b = int(tg[0]), int(tg[1])
            ab = cost_full[start_i, a] + cost_full[a, b]
            ba = cost_full[start_i, b] + cost_full[b, a]
            tg = tg if ab <= ba else tg[::-1]
        return _finish(arr, cost_full, start_i, tg, "trivial", True)
    sub_nodes = np.concatenate([[start_i], tg])
    cost = cost_full[np.ix_(sub_nodes, sub_nodes)]
    method = cfg.method
    if method == "auto":
        method = "dp" if k <= cfg.exact_max_targets else "ortools"
    if method == "dp":
        if k > DP_HARD_LIMIT:
            raise ValueError(f"exact DP refuses {k} > {DP_HARD_LIMIT} targets; use 'ortools'")
        dp, parent, _ = _held_karp(cost)
        full = (1 << k) - 1
        last = int(np.argmin(dp[full]))
        pos = np.asarray(_backtrack(parent, full, last), dtype=np.int64) + 1
        return _finish(arr, cost_full, start_i, sub_nodes[pos], "dp", True)
    if method == "heuristic":
        limit = None if cfg.deterministic else cfg.time_limit_s
        pos = heuristic(cost, cfg.ils_iterations, cfg.seed, limit)
        return _finish(arr, cost_full, start_i, sub_nodes[pos], "heuristic", False)
    pos = _ortools_path(cost, cfg)
    label = "ortools"
    if cfg.polish and cfg.deterministic:
        # the OR-Tools tour and the nearest-neighbour tour, each polished; kicks from the better
        # (greedy descent in OR-Tools can stop in a worse local optimum than the numpy polish
        # of a nearest-neighbour tour, measured at 100 targets)
        pos = iterated_local_search(
            cost, [pos, nearest_neighbour(cost)], cfg.ils_iterations, cfg.seed, None
        )
        label = "ortools+ils"
    elif cfg.polish:
        pos = improve_path(cost, pos)
        label = "ortools+polish"
    return _finish(arr, cost_full, start_i, sub_nodes[pos], label, False)


def solve_k_of_open_path(
    dist: ArrayLike,
    start: int,
    targets: ArrayLike,
    k: int,
    config: TspConfig | None = None,
    *,
    exact_max_targets: int = 14,
    n_starts: int = 8,
) -> TspResult:
    """Shortest open path from ``start`` that visits any ``k`` of ``targets`` (a k-TSP path).

    This is the oracle's problem: with the truly changed objects as targets and ``k = n`` it is
    the shortest possible distance to the ``n``-th change (every other planner's path to its
    ``n``-th change passes ``n`` changed objects, so under the triangle inequality it is at
    least as long).

    Exact (DP layers up to size ``k``) when ``len(targets) <= exact_max_targets``; otherwise a
    heuristic (``optimal=False``): nearest-neighbour paths of ``k`` targets from each of the
    ``n_starts`` targets nearest to the start, each improved by 2-opt / Or-opt and
    drop-one-insert-another moves; the best is returned.

    Args:
        dist: ``(M, M)`` metres. start: start node. targets: ``(m,)`` distinct node indices.
        k: number of targets to visit, ``0 <= k``; ``k >= m`` means all of them.
        config: settings of the underlying solvers.
        exact_max_targets: DP limit for this problem (at most :data:`DP_HARD_LIMIT`).
        n_starts: restarts of the heuristic.
    """
    cfg = config or TspConfig()
    arr = validate_distance_matrix(dist)
    start_i, tg = _validate_nodes(arr.shape[0], start, targets)
    if int(k) != k or k < 0:
        raise ValueError(f"k must be a non-negative integer, got {k!r}")
    if not 0 <= exact_max_targets <= DP_HARD_LIMIT:
        raise ValueError(f"exact_max_targets must be in [0, {DP_HARD_LIMIT}]")
    k = int(k)
    m = tg.size
    if k >= m:
        return solve_open_path(arr, start_i, tg, cfg)
    cost_full = np.rint(arr * COST_SCALE).astype(np.int64)
    if k == 0:
        return _finish(arr, cost_full, start_i, tg[:0], "trivial", True)
    sub_nodes = np.concatenate([[start_i], tg])
    cost = cost_full[np.ix_(sub_nodes, sub_nodes)]
    if m <= exact_max_targets:
        dp, parent, popcount = _held_karp(cost, max_layer=k)
        layer = np.flatnonzero(popcount == k)
        flat = int(np.argmin(dp[layer]))
        row, last = divmod(flat, m)
        pos = np.asarray(_backtrack(parent, int(layer[row]), last), dtype=np.int64) + 1
        return _finish(arr, cost_full, start_i, sub_nodes[pos], "dp", True)
    firsts = np.argsort(cost[0, 1:], kind="stable")[:n_starts] + 1
    starts = [greedy_k(cost, k, int(f)) for f in firsts]
    polished = [k_of_local_search(cost, pos) for pos in starts]
    best = min(polished, key=lambda pos: path_length(cost, 0, pos))
    return _finish(arr, cost_full, start_i, sub_nodes[best], "heuristic", False)
