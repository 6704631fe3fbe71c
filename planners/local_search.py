"""Numpy local search for open paths on integer costs (the TSP's polish and heuristics).

Used by :mod:`vsg_sim.planners.tsp` (which documents the methods). Paths are arrays of node positions
into a cost matrix ``(k+1, k+1)`` whose node 0 is the start; a dummy end node with zero-cost
incoming arcs (:func:`with_dummy_end`) turns an open path into one with a fixed end.

* :func:`improve_path`: best-improvement 2-opt and Or-opt (segments of 1-3, both orientations)
  until no move improves; asymmetric matrices are supported;
* :func:`iterated_local_search`: that, from the best of several starts, then seeded
  double-bridge kicks, each kept when it shortens the path;
* :func:`nearest_neighbour`, :func:`greedy_k`, :func:`k_of_local_search`: constructions and
  the drop-one-insert-another search of the k-of-n path.
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "INF",
    "greedy_k",
    "heuristic",
    "improve_path",
    "iterated_local_search",
    "k_of_local_search",
    "nearest_neighbour",
    "path_cost",
    "with_dummy_end",
]

INF: int = 2**60
_INF = INF


def with_dummy_end(cost: NDArray[np.int64]) -> NDArray[np.int64]:
    """Append a dummy end node (last row/column, all zero) so an open path becomes a fixed-end one."""
    m = cost.shape[0]
    ext = np.zeros((m + 1, m + 1), dtype=np.int64)
    ext[:m, :m] = cost
    return ext


@lru_cache(maxsize=64)
def _move_masks(k: int) -> tuple[NDArray[np.bool_], tuple[NDArray[np.bool_], ...]]:
    """Invalid-move masks for a path with ``k`` movable positions (cached per ``k``)."""
    pos = np.arange(1, k + 1)
    two_opt_bad = pos[None, :] <= pos[:, None]  # need j > i
    or_bad = []
    for seg in (1, 2, 3):
        s = np.arange(1, k - seg + 2)[:, None]
        j = np.arange(0, k + 1)[None, :]
        or_bad.append((j >= s - 1) & (j <= s + seg - 1))
    return two_opt_bad, tuple(or_bad)


def _local_search(ext: NDArray[np.int64], path: NDArray[np.int64], max_rounds: int) -> int:
    """Best-improvement 2-opt + Or-opt (segments of 1-3, both orientations), in place.

    ``path`` ``(k+2,)``: node 0 (start) first, the dummy end last; only positions ``1..k`` move.
    Works for asymmetric matrices (reversed segments are costed with reversed arcs). Every
    round permutes the matrix into path order once, so all deltas are slices of one array.
    Returns the number of improving moves applied.
    """
    k = path.size - 2
    n_moves = 0
    if k < 2:
        return 0
    two_opt_bad, or_bad = _move_masks(k)
    for _ in range(max_rounds):
        m = ext[np.ix_(path, path)]  # (k+2, k+2), m[u, v] = cost(path[u] -> path[v])
        fwd = np.diagonal(m, 1)  # (k+1,) arc u -> u+1
        bwd = np.diagonal(m, -1)  # (k+1,) arc u+1 -> u
        f_cum = np.concatenate([[0], np.cumsum(fwd)])  # (k+2,)
        b_cum = np.concatenate([[0], np.cumsum(bwd)])
        internal = b_cum[1 : k + 1] - f_cum[1 : k + 1]  # (k,) at positions 1..k
        d2 = (
            m[0:k, 1 : k + 1]
            + m[1 : k + 1, 2 : k + 2]
            - fwd[0:k, None]
            - fwd[None, 1 : k + 1]
            + internal[None, :]
            - internal[:, None]
        )
        d2[two_opt_bad] = _INF
        flat = int(np.argmin(d2))
        i2, j2 = divmod(flat, k)
        best_delta = int(d2[i2, j2])
        best_move: tuple[int, int, int, int] | None = None
        if best_delta < 0:
            best_move = (0, i2 + 1, j2 + 1, 0)
        else:
            best_delta = 0
        for seg in (1, 2, 3):
            if seg >= k:
                break
            ns = k - seg + 1  # segment starts s = 1..ns, ends e = s + seg - 1
            removal = fwd[0:ns] + fwd[seg : seg + ns] - np.diagonal(m, seg + 1)[0:ns]
            base = -fwd[None, 0 : k + 1] - removal[:, None]
            ins_f = base + m[0 : k + 1, 1 : ns + 1].T + m[seg : seg + ns, 1 : k + 2]
            ins_f[or_bad[seg - 1]] = _INF
            flat = int(np.argmin(ins_f))
            r, c = divmod(flat, k + 1)
            if ins_f[r, c] < best_delta:
                best_delta = int(ins_f[r, c])
                best_move = (seg, r + 1, c, 0)
            if seg > 1:
                inner = (b_cum[seg : seg + ns] - b_cum[1 : ns + 1]) - (
                    f_cum[seg : seg + ns] - f_cum[1 : ns + 1]
                )
                ins_r = (
                    base
                    + m[0 : k + 1, seg : seg + ns].T
                    + m[1 : ns + 1, 1 : k + 2]
                    + inner[:, None]
                )
                ins_r[or_bad[seg - 1]] = _INF
                flat = int(np.argmin(ins_r))
                r, c = divmod(flat, k + 1)
                if ins_r[r, c] < best_delta:
                    best_delta = int(ins_r[r, c])
                    best_move = (seg, r + 1, c, 1)
        if best_move is None:
            break
        kind, i, j, rev = best_move
        if kind == 0:
            path[i : j + 1] = path[i : j + 1][::-1].copy()
        else:
            segment = path[i : i + kind].copy()
            if rev:
                segment = segment[::-1]
            rest = np.concatenate([path[:i], path[i + kind :]])
            insert_at = j + 1 if j < i else j + 1 - kind
            path[:] = np.concatenate([rest[:insert_at], segment, rest[insert_at:]])
        n_moves += 1
    return n_moves


def path_cost(ext: NDArray[np.int64], path: NDArray[np.int64]) -> int:
    return int(ext[path[:-1], path[1:]].sum())


def _double_bridge(path: NDArray[np.int64], rng: np.random.Generator) -> NDArray[np.int64]:
    """A double-bridge kick: swap two adjacent segments inside a window of <= 50 positions (the
    whole path up to 50 targets: measured at 50, a 30-position window left twice the gap)."""
    k = path.size - 2
    window = min(k, 50)
    lo = int(rng.integers(1, k - window + 2))
    a, b, c = (int(x) for x in np.sort(rng.choice(np.arange(lo, lo + window), 3, replace=False)))
    out = path.copy()
    out[a:c] = np.concatenate([path[b:c], path[a:b]])
    return out


def improve_path(
    cost: NDArray[np.int64], order: ArrayLike, *, max_rounds: int = 10_000
) -> NDArray[np.int64]:
    """Polish an open path with 2-opt and Or-opt moves until no move improves it.

    Args:
        cost: integer costs ``(k+1, k+1)``; node 0 is the start, ``1..k`` the targets.
        order: a permutation of ``1..k``, shape ``(k,)``.
        max_rounds: cap on improving moves.

    Returns:
        The improved order, shape ``(k,)`` (never worse than ``order``).
    """
    seq = np.asarray(order, dtype=np.int64)
    k = cost.shape[0] - 1
    if seq.shape != (k,) or not np.array_equal(np.sort(seq), np.arange(1, k + 1)):
        raise ValueError(f"order must be a permutation of 1..{k}, got {seq.tolist()}")
    ext = with_dummy_end(cost)
    path = np.concatenate([[0], seq, [k + 1]]).astype(np.int64)
    _local_search(ext, path, max_rounds)
    return path[1:-1].copy()


def nearest_neighbour(cost: NDArray[np.int64]) -> NDArray[np.int64]:
    k = cost.shape[0] - 1
    left = np.ones(k + 1, dtype=bool)
    left[0] = False
    cur = 0
    out = np.empty(k, dtype=np.int64)
    for t in range(k):
        row = np.where(left, cost[cur], _INF)
        cur = int(np.argmin(row))
        out[t] = cur
        left[cur] = False
    return out


def iterated_local_search(
    cost: NDArray[np.int64],
    starts: list[NDArray[np.int64]],
    iterations: int,
    seed: int,
    time_limit_s: float | None,
) -> NDArray[np.int64]:
    """2-opt / Or-opt from each of ``starts`` (permutations of ``1..k``); from the best local
    optimum, seeded double-bridge kicks, each followed by the local search and kept when it
    shortens the path."""
    t0 = time.perf_counter()
    k = cost.shape[0] - 1
    ext = with_dummy_end(cost)
    polished = []
    for start in starts:
        path = np.concatenate([[0], start, [k + 1]]).astype(np.int64)
        _local_search(ext, path, 10_000)
        polished.append((path_cost(ext, path), path))
    best_cost, best = min(polished, key=lambda cp: cp[0])  # ties: the first start
    if k < 8:
        return best[1:-1].copy()
    rng = np.random.default_rng(seed)
    for _ in range(iterations):
        if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
            break
        cand = _double_bridge(best, rng)
        _local_search(ext, cand, 10_000)
        c = path_cost(ext, cand)
        if c < best_cost:
            best, best_cost = cand, c
    return best[1:-1].copy()


def heuristic(
    cost: NDArray[np.int64], iterations: int, seed: int, time_limit_s: float | None
) -> NDArray[np.int64]:
    return iterated_local_search(cost, [nearest_neighbour(cost)], iterations, seed, time_limit_s)


def greedy_k(cost: NDArray[np.int64], k: int, first: int) -> NDArray[np.int64]:
    """Nearest-neighbour path from node 0 over ``k`` of the targets ``1..m``, first visiting ``first``."""
    m = cost.shape[0] - 1
    left = np.ones(m + 1, dtype=bool)
    left[[0, first]] = False
    out = [first]
    cur = first
    for _ in range(k - 1):
        cur = int(np.argmin(np.where(left, cost[cur], _INF)))
        out.append(cur)
        left[cur] = False
    return np.asarray(out, dtype=np.int64)


def k_of_local_search(
    cost: NDArray[np.int64], order: NDArray[np.int64], max_rounds: int = 1000
) -> NDArray[np.int64]:
    """Improve a path over ``k`` of the targets: 2-opt / Or-opt, and drop-one-insert-another.

    ``cost`` ``(m+1, m+1)``, ``order`` ``(k,)`` distinct values in ``1..m``; returns ``(k,)``.
    """
    m = cost.shape[0] - 1
    k = order.size
    sel = order.astype(np.int64).copy()
    for _ in range(max_rounds):
        sub = np.concatenate([[0], sel])
        local = improve_path(cost[np.ix_(sub, sub)], np.arange(1, k + 1))
        sel = sub[local]
        ext = with_dummy_end(cost)
        dummy = m + 1
        p = np.concatenate([[0], sel, [dummy]])
        unselected = np.setdiff1d(np.arange(1, m + 1), sel)
        if unselected.size == 0:
            break
        current = path_cost(ext, p)
        best_gain = 0
        best_path: NDArray[np.int64] | None = None
        for q in range(1, k + 1):
            pr = np.delete(p, q)  # (k+1,) start .. dummy
            a = pr[:-1][None, :]
            b = pr[1:][None, :]
            u = unselected[:, None]
            ins = ext[a, u] + ext[u, b] - ext[a, b]  # (|U|, k)
            flat = int(np.argmin(ins))
            ui, j = divmod(flat, ins.shape[1])
            new_cost = path_cost(ext, pr) + int(ins[ui, j])
            if current - new_cost > best_gain:
                best_gain = current - new_cost
                best_path = np.concatenate([pr[: j + 1], [unselected[ui]], pr[j + 1 :]])
        if best_path is None:
            break
        sel = best_path[1:-1]
    return sel
