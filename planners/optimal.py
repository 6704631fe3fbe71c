"""The Bayes-optimal search for n changes: exact dynamic programming over what was sensed.

Problem
-------
``C`` candidate viewpoints (nodes of a distance matrix), a robot at a start node, a joint
distribution of which candidates changed, noiseless sensing at each visited candidate. The
robot drives to one unvisited candidate at a time and senses it; it stops when ``n`` changes
were found, or when every candidate was visited (then it has driven what it drove: the episode
loop's rule, :func:`vsg_sim.planners.episode.run_episode`; there is no early stop). A policy
maps what was sensed to the next candidate; the Bayes-optimal one minimises the expected
metres driven. This is a finite-horizon MDP over belief states with deterministic
observations, so backward induction over every reachable belief state (Bellman's principle)
gives the optimal adaptive policy and its value exactly; what makes it tractable here is that
the belief is small:

* :func:`optimal_policy_independent`: independent changes with probabilities ``p``. The
  belief after visiting the set ``V`` with ``f`` changes found is the product of the unvisited
  marginals, so the state is ``(node, V, f)``: ``2^C * C * n`` values, ``O(2^C C^2 n)`` work.
  This is the Held-Karp subset DP (Held and Karp 1962) with the found count added.
* :func:`optimal_policy_scenarios`: any joint distribution given as ``M`` weighted outcome
  vectors (samples of the generator's change process, cascades included). The belief is the
  set of scenarios that agree with what was sensed, so the state is ``(node, V, the outcome
  pattern on V)``: the DP over version spaces of the optimal decision-tree problem (Garey
  1972; adaptive stochastic optimisation, Golovin and Krause 2011), here with travel costs.
  ``O(2^C C^2 M)`` work, ``2^C * C * M`` values.

Both are exact for the distribution they are given. The general problem (a searcher path over
a graph) is NP-hard (Trummel and Weisinger 1986), so the cost is exponential in ``C``; no
index policy is optimal with travel costs (Weitzman's 1979 Pandora's-box indices are optimal
only when inspection costs do not depend on where the robot is).

Conditioning on "at least n"
----------------------------
The benchmark plays a (pair, n) trial only when the pair has at least ``n`` detectable
changes (:func:`vsg_sim.benchmark.jobs.plan_jobs`), so its trials are drawn from the change
distribution conditioned on ``S >= n``, ``S`` the number of changed candidates. Both DPs
condition on that event by default (``condition_on_at_least_n=True``), which makes their
values the expected distance over the trials the benchmark plays. Under independence the
conditioned belief after ``(V, f)`` is the product law on the unvisited set ``R`` conditioned
on ``S_R >= r`` (``r = n - f``), so the state stays ``(node, V, f)`` and the next candidate
``j`` changed with probability (Bayes' rule)::

    P(X_j = 1 | V, f, S >= n) = p_j P(S_{R \\ j} >= r - 1) / P(S_R >= r)

with the Poisson-binomial tails ``P(S_R >= r)`` computed for every subset ``R`` exactly by
the recursion ``T(R + j, r) = p_j T(R, r - 1) + (1 - p_j) T(R, r)`` (:func:`at_least_tail`;
the conditional-Bernoulli law of Chen, Dempster and Liu 1994, with ">=" instead of "=").
States of probability 0 under the condition keep the unconditioned ``p_j`` (any value would
do: they are never reached). The scenario DP conditions by dropping scenarios with fewer than
``n`` changes.

Limits (measured with ``benchmarks/bench_optimal.py``; docs/benchmark.md has the table)
-------------------------------------------------------------------------------------
The value tables are float64: ``2^C C (n + 1)`` values (independent), ``2^C C M``
(scenarios, ``M`` the distinct scenarios kept). Both functions refuse (``ValueError``) a
problem whose arrays would exceed ``max_bytes`` (default 1.5 GB: with the interpreter, within
the design's 2 GB budget) or ``C >`` :data:`MAX_DP_CANDIDATES`. Measured on the 2-core
development machine (n = 3): C = 10 takes 0.01 s (independent) and 0.06 s (268 distinct
scenarios), under 90 MB; C = 14 0.09 s and 1.4 s (210 scenarios, 570 MB); the independent DP
reaches C = 20 in 10-13 s and 1 GB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.tsp import validate_distance_matrix

__all__ = [
    "DEFAULT_MAX_BYTES",
    "MAX_DP_CANDIDATES",
    "IndependentPolicy",
    "ScenarioPolicy",
    "at_least_tail",
    "optimal_policy_independent",
    "optimal_policy_scenarios",
    "prob_at_least",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: The most candidates either DP accepts (``2^20`` subsets; the byte limit usually binds first).
MAX_DP_CANDIDATES = 20
#: Default cap on a DP's value table, bytes.
DEFAULT_MAX_BYTES = 1.5e9


def _layers(c: int) -> list[IntArray]:
    """Subsets of ``c`` candidates as bitmasks, grouped by size: ``out[k]`` has popcount ``k``."""
    masks = np.arange(1 << c, dtype=np.int64)
    size = np.bitwise_count(masks)
    return [masks[size == k] for k in range(c + 1)]


def _inputs(
    distances: ArrayLike, nodes: ArrayLike, n: int, start: int
) -> tuple[FloatArray, IntArray]:
    """Validated ``(K, K)`` distances and ``(C,)`` candidate nodes (and ``n``, ``start``)."""
    dist = validate_distance_matrix(distances, "distances")
    nd = np.asarray(nodes)
    if nd.ndim != 1 or nd.size == 0 or not np.issubdtype(nd.dtype, np.integer):
        raise ValueError(f"nodes must be a non-empty 1-D integer array, got {nd!r}")
    if ((nd < 0) | (nd >= dist.shape[0])).any() or np.unique(nd).size != nd.size:
        raise ValueError(f"nodes must be distinct node indices in [0, {dist.shape[0]})")
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if int(start) != start or not 0 <= start < dist.shape[0]:
        raise ValueError(f"start must be a node index in [0, {dist.shape[0]}), got {start!r}")
    return dist, nd.astype(np.int64)


def _check_size(c: int, per_value: int, max_bytes: float) -> None:
    """Refuse a DP whose tables and largest layer's working arrays would hold more than
    ``max_bytes``: ``2^C (C + 1)`` float64 rows of ``per_value`` values (the values, the
    tails), and ``C + 4`` rows per visited set of the largest layer (the scenario DP's
    continuation values, labels, sort buffers; measured: within 10% of the peak RSS above the
    interpreter's at C = 12 - 16)."""
    rows = float(1 << min(c, 62)) * (c + 1) + (c + 4.0) * math.comb(c, c // 2)
    need = 8.0 * rows * per_value
    if c > MAX_DP_CANDIDATES or need > max_bytes:
        raise ValueError(
            f"the exact DP over {c} candidates needs {need / 1e9:.3g} GB of arrays (limit "
            f"{max_bytes / 1e9:.3g} GB, at most {MAX_DP_CANDIDATES} candidates): use fewer "
            "candidates (or scenarios), or a heuristic planner such as expected_distance"
        )


def _mask(flags: ArrayLike, c: int, name: str) -> int:
    """A ``(C,)`` bool array as a bitmask (bit ``k`` = candidate ``k``)."""
    arr = np.asarray(flags)
    if arr.shape != (c,):
        raise ValueError(f"{name} must have shape ({c},) (one flag per candidate), got {arr.shape}")
    return int(np.sum(np.left_shift(1, np.flatnonzero(arr).astype(np.int64)), dtype=np.int64))


def at_least_tail(probs: ArrayLike, n: int) -> FloatArray:
    """Poisson-binomial tails of every subset: ``T[R, r] = P(S_R >= r)``.

    Args:
        probs: ``(C,)`` independent change probabilities.
        n: the largest ``r``.

    Returns:
        ``(2^C, n + 1)`` float64; row ``R`` is the bitmask of a subset, ``T[:, 0] = 1``.
    """
    p = np.asarray(probs, dtype=np.float64)
    t = np.zeros((1 << p.size, n + 1))
    t[0, 0] = 1.0
    for j in range(p.size):
        # subsets whose highest candidate is j, from those without it (all positive terms,
        # so small tails keep their relative precision)
        lo, hi = t[: 1 << j], t[1 << j : 2 << j]
        hi[:, 0] = 1.0
        hi[:, 1:] = p[j] * lo[:, :-1] + (1.0 - p[j]) * lo[:, 1:]
    return t


def prob_at_least(probs: ArrayLike, n: int) -> float:
    """``P(S >= n)`` for independent changes with probabilities ``probs`` (``(C,)``)."""
    count = np.zeros(int(n) + 1)  # P(S = k) for k < n, and P(S >= n) in the last slot
    count[0] = 1.0
    for q in np.asarray(probs, dtype=np.float64):
        new = count * (1.0 - q)
        new[1:] += count[:-1] * q
        new[-1] += count[-1] * q  # at least n stays at least n
        count = new
    return float(count[-1])


class _PolicyQueries:
    """``value`` and ``next_candidate`` from a policy's ``action_values(node, visited, seen)``,
    where ``seen`` is what the belief needs beyond the visited set (the number found under
    independence, the sensed outcomes for scenarios)."""

    def action_values(self, node: int, visited: ArrayLike, seen: Any) -> FloatArray:
        raise NotImplementedError

    def value(self, node: int, visited: ArrayLike, seen: Any) -> float:
        """Optimal expected metres still to drive from this state (0 once done)."""
        av = self.action_values(node, visited, seen)
        return float(av.min()) if np.isfinite(av).any() else 0.0

    def next_candidate(self, node: int, visited: ArrayLike, seen: Any) -> int | None:
        """The optimal next candidate (an index into :attr:`nodes`; ties: the lowest), or
        ``None`` when ``n`` were found or nothing is left."""
        av = self.action_values(node, visited, seen)
        return int(np.argmin(av)) if np.isfinite(av).any() else None


@dataclass(frozen=True)
class IndependentPolicy(_PolicyQueries):
    """The optimal policy of :func:`optimal_policy_independent`; ``C`` candidates.

    Attributes:
        distances: ``(K, K)`` metres.
        nodes: ``(C,)`` node of each candidate in ``distances``.
        probs: ``(C,)`` independent change probabilities.
        n: changes to find.
        conditioned: the belief is conditioned on at least ``n`` changes among the candidates.
        values: ``(2^C, C, n + 1)`` ``values[V, u, f]``: optimal expected metres still to
            drive from candidate ``u`` (in ``V``) with the set ``V`` visited and ``f`` found.
        tail: ``(2^C, n + 1)`` :func:`at_least_tail` of ``probs``.
        start: the start node of :attr:`expected`.
    """

    distances: FloatArray
    nodes: IntArray
    probs: FloatArray
    n: int
    conditioned: bool
    values: FloatArray
    tail: FloatArray
    start: int = 0

    @property
    def expected(self) -> float:
        """Expected metres of the optimal policy from :attr:`start` (the ceiling)."""
        empty = np.zeros(self.nodes.size, dtype=bool)
        return self.value(self.start, empty, 0)

    def posterior(self, visited: ArrayLike, found: int) -> FloatArray:
        """``(C,)`` probability that each unvisited candidate changed, given ``(V, found)``
        (0 at visited candidates)."""
        c = self.nodes.size
        mask = _mask(visited, c, "visited")
        left = np.flatnonzero(((mask >> np.arange(c)) & 1) == 0)
        out = np.zeros(c)
        r = self.n - int(found)
        if r <= 0 or left.size == 0:
            return out
        q = self.probs[left].copy()
        if self.conditioned:
            rest = ((1 << c) - 1) ^ mask
            den = self.tail[rest, r]
            if den > 0:
                num = self.probs[left] * self.tail[rest ^ (1 << left), r - 1]
                q = np.minimum(num / den, 1.0)
        out[left] = q
        return out

    def action_values(self, node: int, visited: ArrayLike, found: int) -> FloatArray:
        """``(C,)`` expected metres of going to each candidate next, then acting optimally
        (``inf`` at visited candidates, and everywhere once ``n`` were found)."""
        c = self.nodes.size
        vis = np.asarray(visited, dtype=bool)
        mask = _mask(vis, c, "visited")
        out = np.full(c, np.inf)
        f = int(found)
        if f >= self.n or vis.all():
            return out
        js = np.flatnonzero(~vis)
        q = self.posterior(vis, f)[js]
        nxt = self.values[mask | (1 << js), js]  # (K, n + 1)
        out[js] = self.distances[node, self.nodes[js]] + q * nxt[:, f + 1] + (1 - q) * nxt[:, f]
        return out


def _independent_posterior(
    probs: FloatArray, tail: FloatArray, masks: IntArray, j: int, n: int, conditioned: bool
) -> FloatArray:
    """``(B, n)``: P(candidate ``j`` changed | visited ``masks[b]``, ``f`` found), f < n."""
    p = probs[j]
    if not conditioned:
        return np.full((masks.size, n), p)
    rest = ((1 << probs.size) - 1) ^ masks  # unvisited, j included
    r = n - np.arange(n)  # still to find at f = 0 .. n - 1
    den = tail[rest][:, r]
    num = p * tail[rest ^ (1 << j)][:, r - 1]
    safe = den > 0  # a state of probability 0 under the condition keeps p (never reached)
    return np.where(safe, np.minimum(num / np.where(safe, den, 1.0), 1.0), p)


def _independent_layer(
    values: FloatArray,
    masks: IntArray,
    d: FloatArray,
    probs: FloatArray,
    tail: FloatArray,
    n: int,
    conditioned: bool,
) -> FloatArray:
    """``(B, C, n)`` optimal values of the visited sets ``masks`` (one popcount), f < n."""
    c = probs.size
    best = np.full((masks.size, c, n), np.inf)
    for j in range(c):
        rows = np.flatnonzero(((masks >> j) & 1) == 0)
        if rows.size == 0:
            continue
        nxt = values[masks[rows] | (1 << j), j]  # (B_j, n + 1), from j after sensing it
        q = _independent_posterior(probs, tail, masks[rows], j, n, conditioned)
        cont = q * nxt[:, 1:] + (1.0 - q) * nxt[:, :-1]  # (B_j, n)
        # rows u outside the mask hold unused values (a successor is read only at u = j)
        best[rows] = np.minimum(best[rows], d[:, j][None, :, None] + cont[:, None, :])
    return best


def optimal_policy_independent(
    distances: ArrayLike,
    nodes: ArrayLike,
    probs: ArrayLike,
    n: int,
    *,
    start: int = 0,
    condition_on_at_least_n: bool = True,
    max_bytes: float = DEFAULT_MAX_BYTES,
) -> IndependentPolicy:
    """The Bayes-optimal policy for independent changes, by exact DP over ``(node, V, f)``.

    ``J(u, V, f) = min_{j not in V} d(u, j) + q_j J(j, V + j, f + 1) + (1 - q_j) J(j, V + j, f)``
    with ``J(., ., n) = 0`` (done) and ``J(., all, f) = 0`` (ran out), ``q_j`` the change
    probability of ``j`` given the state (``p_j``, or conditioned on at least ``n`` changes:
    module docstring). Solved layer by layer over visited sets of decreasing size, vectorised
    over the sets of a layer.

    Args:
        distances: ``(K, K)`` metres (node 0 the robot's start in a planning problem).
        nodes: ``(C,)`` the candidates' nodes in ``distances`` (object ``i`` is node ``i + 1``).
        probs: ``(C,)`` independent change probabilities of the candidates.
        n: changes to find.
        start: the start node of :attr:`IndependentPolicy.expected`.
        condition_on_at_least_n: condition on ``S >= n`` (the default: the benchmark plays
            only trials with at least ``n`` detectable changes, :mod:`vsg_sim.benchmark.jobs`).
        max_bytes: refuse a value table larger than this.

    Raises:
        ValueError: bad inputs, a table over ``max_bytes``, or conditioning on an event of
            probability 0 (fewer than ``n`` candidates can change).
    """
    dist, nd = _inputs(distances, nodes, n, start)
    c = nd.size
    _check_size(c, n + 1, max_bytes)
    p = np.asarray(probs, dtype=np.float64)
    if p.shape != (c,) or not np.isfinite(p).all() or (p < 0).any() or (p > 1).any():
        raise ValueError(f"probs must hold {c} probabilities in [0, 1], got {p!r}")
    tail = at_least_tail(p, n)
    if condition_on_at_least_n and tail[-1, n] <= 0:
        raise ValueError(
            f"conditioning on at least {n} changes: they have probability 0 among these "
            f"{c} candidates (use condition_on_at_least_n=False)"
        )
    d = dist[np.ix_(nd, nd)]
    values = np.zeros((1 << c, c, n + 1))
    for masks in reversed(_layers(c)[1:-1]):  # the full set (ran out) stays 0
        values[masks, :, :n] = _independent_layer(
            values, masks, d, p, tail, n, condition_on_at_least_n
        )
    return IndependentPolicy(dist, nd, p, int(n), condition_on_at_least_n, values, tail, start)


@dataclass(frozen=True)
class ScenarioPolicy(_PolicyQueries):
    """The optimal policy of :func:`optimal_policy_scenarios`; ``C`` candidates, ``M``
    distinct scenarios kept.

    Attributes:
        distances: ``(K, K)`` metres.
        nodes: ``(C,)`` node of each candidate in ``distances``.
        bits: ``(M,)`` int64, each scenario's changed candidates as a bitmask.
        weights: ``(M,)`` probabilities of the scenarios (summing to 1; duplicates merged,
            scenarios with fewer than ``n`` changes dropped when conditioned).
        n: changes to find.
        values: ``(2^C, C, M)`` ``values[V, u, s]``: optimal expected metres still to drive
            from candidate ``u`` with ``V`` visited, in the belief state scenario ``s`` leads
            to (the scenarios agreeing with ``s`` on ``V``).
        start: the start node of :attr:`expected`.
    """

    distances: FloatArray
    nodes: IntArray
    bits: IntArray
    weights: FloatArray
    n: int
    values: FloatArray
    start: int = 0

    @property
    def expected(self) -> float:
        """Expected metres of the optimal policy from :attr:`start` (the ceiling)."""
        empty = np.zeros(self.nodes.size, dtype=bool)
        return self.value(self.start, empty, empty)

    def action_values(self, node: int, visited: ArrayLike, changed: ArrayLike) -> FloatArray:
        """``(C,)`` expected metres of going to each candidate next, then acting optimally
        (``inf`` at visited candidates, and everywhere once ``n`` were found).

        Raises:
            ValueError: no scenario agrees with what was sensed.
        """
        c = self.nodes.size
        vis = np.asarray(visited, dtype=bool)
        mask = _mask(vis, c, "visited")
        seen = _mask(np.asarray(changed, dtype=bool) & vis, c, "changed")
        agree = (self.bits & mask) == seen
        if not agree.any():
            raise ValueError("no scenario agrees with what was sensed (an unseen outcome)")
        out = np.full(c, np.inf)
        if int(np.bitwise_count(seen)) >= self.n or vis.all():
            return out
        w = np.where(agree, self.weights, 0.0)
        js = np.flatnonzero(~vis)
        nxt = self.values[mask | (1 << js), js]  # (K, M)
        out[js] = self.distances[node, self.nodes[js]] + nxt @ (w / w.sum())
        return out


def _scenario_layer(
    values: FloatArray, masks: IntArray, d: FloatArray, bits: IntArray, w: FloatArray, n: int
) -> None:
    """Fill ``values[masks]`` (visited sets of one popcount) from the larger sets' values."""
    b, m, c = masks.size, bits.size, d.shape[0]
    seen = bits[None, :] & masks[:, None]  # (B, M) each scenario's outcomes on V
    # one label per belief state: (visited set, outcome pattern on it)
    _, lab = np.unique(np.arange(b)[:, None] * (1 << c) + seen, return_inverse=True)
    lab = lab.reshape(b, m)
    mass = np.bincount(lab.ravel(), weights=np.broadcast_to(w, (b, m)).ravel())
    # cont[j, b, s]: expected metres after sensing j from the belief state of s (inf: j in V)
    cont = np.full((c, b, m), np.inf)
    for j in range(c):
        rows = np.flatnonzero(((masks >> j) & 1) == 0)
        if rows.size == 0:
            continue
        nxt = values[masks[rows] | (1 << j), j]  # (B_j, M)
        labels = lab[rows]
        total = np.bincount(labels.ravel(), weights=(nxt * w).ravel(), minlength=mass.size)
        cont[j, rows] = (total / mass)[labels]
    done = np.bitwise_count(seen) >= n  # n found: the robot stops
    for u in range(c):  # one (B_u, M) slab at a time keeps the temporaries small
        rows = np.flatnonzero((masks >> u) & 1)
        best = np.full((rows.size, m), np.inf)
        for j in range(c):
            np.minimum(best, cont[j, rows] + d[u, j], out=best)
        best[done[rows]] = 0.0
        values[masks[rows], u] = best


def optimal_policy_scenarios(
    distances: ArrayLike,
    nodes: ArrayLike,
    outcomes: ArrayLike,
    n: int,
    weights: ArrayLike | None = None,
    *,
    start: int = 0,
    condition_on_at_least_n: bool = True,
    max_bytes: float = DEFAULT_MAX_BYTES,
) -> ScenarioPolicy:
    """The Bayes-optimal policy for a joint distribution given as weighted scenarios.

    The belief after visiting ``V`` is the set of scenarios that agree with the sensed
    outcomes on ``V``; the DP runs over ``(node, V, that set)``, the set named by the outcome
    pattern on ``V`` (memoised per scenario: ``values[V, u, s]``), layer by layer over
    visited sets of decreasing size. Exact for the empirical distribution of the scenarios
    (with samples of a process, a Monte-Carlo estimate of the process's optimum, optimistic
    for few samples: the policy is tuned to the very samples it is scored on).

    Args:
        distances: ``(K, K)`` metres.
        nodes: ``(C,)`` the candidates' nodes in ``distances``.
        outcomes: ``(M, C)`` bool, scenario ``s`` changes candidate ``k``.
        n: changes to find.
        weights: ``(M,)`` non-negative weights (``None``: equal); normalised here.
        start: the start node of :attr:`ScenarioPolicy.expected`.
        condition_on_at_least_n: drop scenarios with fewer than ``n`` changes (the default,
            as the benchmark: :func:`optimal_policy_independent`).
        max_bytes: refuse a value table larger than this.

    Raises:
        ValueError: bad inputs, a table over ``max_bytes``, or no scenario left.
    """
    dist, nd = _inputs(distances, nodes, n, start)
    c = nd.size
    out = np.asarray(outcomes)
    if out.ndim != 2 or out.shape[1] != c or out.shape[0] == 0:
        raise ValueError(f"outcomes must have shape (M, {c}) with M >= 1, got {out.shape}")
    w = np.ones(out.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (out.shape[0],) or not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(f"weights must be {out.shape[0]} finite non-negative numbers")
    bits = (out.astype(bool).astype(np.int64) << np.arange(c, dtype=np.int64)).sum(axis=1)
    keep = (w > 0) & ((np.bitwise_count(bits) >= n) if condition_on_at_least_n else True)
    if not keep.any():
        raise ValueError(f"no scenario of positive weight with at least {n} changes")
    bits, inverse = np.unique(bits[keep], return_inverse=True)  # duplicates merged
    mass = np.bincount(inverse, weights=w[keep]).astype(np.float64)
    _check_size(c, bits.size, max_bytes)
    w = mass / mass.sum()
    d = dist[np.ix_(nd, nd)]
    values = np.zeros((1 << c, c, bits.size))
    for masks in reversed(_layers(c)[1:-1]):
        _scenario_layer(values, masks, d, bits, w, n)
    return ScenarioPolicy(dist, nd, bits.astype(np.int64), w, int(n), values, start)
