"""Expected-distance re-planning planner (this project's own design).

Criterion
---------
For a visiting sequence ``s_1, ..., s_L`` from the robot's node with arc lengths ``d_1..d_L``
and independent change probabilities ``q_k = p(s_k)``, the robot drives arc ``k`` only while
fewer than ``r`` changes have been found before it, so

    E[distance to the r-th change] = sum_k d_k * P(N_{k-1} < r),

where ``N_{k-1}`` is the (Poisson-binomial) number of changes among ``s_1..s_{k-1}``. If the
sequence holds fewer than ``r`` changes the robot drives all of it. This is computed exactly,
batched over thousands of candidate sequences at once (``O(B L r)`` numpy work).

Policy (receding horizon)
-------------------------
At every decision (after every observation) the planner minimises this expectation over
sequences of the unvisited non-structural objects, with ``r = n - found``:

1. candidate seeds: the previous plan without the visited objects; VSG-Planner's sequence
   (TSP over the ``r + 3`` most likely objects, then a TSP over the rest); a greedy
   ``p / d`` ratio sequence (at reset also the coverage TSP);
2. the best seed is improved by best-improvement local search over relocation and segment
   reversal moves touching the first ``horizon`` positions, every move scored exactly;
3. the first object of the best sequence is visited.

Since VSG-Planner's own sequence is among the seeds and moves are accepted only if they lower
the expected distance, the plan is never worse in expectation than VSG-Planner's sequence from
the same state (the usual rollout-improvement argument). With calibrated probabilities this
translates into shorter mean distances; with badly calibrated ones it can still lose.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from vsg_sim.planners.base import (
    Observation,
    Planner,
    PlanningProblem,
    RealisedChanges,
    combine_change_probabilities,
    plan_path,
)
from vsg_sim.planners.needs import Need
from vsg_sim.planners.tsp import TspConfig

__all__ = ["ExpectedDistancePlanner", "ExpectedDistanceTrueProbPlanner", "expected_distance"]


def expected_distance(
    distances: NDArray[np.float64],
    from_node: int,
    sequences: NDArray[np.int64],
    probs: NDArray[np.float64],
    r: int,
) -> NDArray[np.float64]:
    """Expected distance to the ``r``-th change along each sequence, with independent changes.

    Args:
        distances: ``(M, M)`` metres.
        from_node: node the robot stands at.
        sequences: ``(B, L)`` node indices (each row one visiting sequence).
        probs: ``(M,)`` change probability per node (``probs[from_node]`` unused).
        r: changes still to find, ``r >= 1``.

    Returns:
        ``(B,)`` expected metres.
    """
    if r < 1:
        raise ValueError(f"r must be >= 1, got {r}")
    b, length = sequences.shape
    if length == 0:
        return np.zeros(b)
    prev = np.concatenate([np.full((b, 1), from_node, dtype=np.int64), sequences[:, :-1]], axis=1)
    arcs = distances[prev, sequences]  # (B, L)
    q = probs[sequences]  # (B, L)
    # count distribution of changes found so far, capped: columns 0..r-1 (mass >= r dropped)
    count = np.zeros((b, r))
    count[:, 0] = 1.0
    total = np.zeros(b)
    for k in range(length):
        alive = count.sum(axis=1)  # P(N_{k-1} < r)
        total += arcs[:, k] * alive
        qk = q[:, k : k + 1]
        moved = count * qk
        count = count * (1.0 - qk)
        count[:, 1:] += moved[:, :-1]
    return total


@lru_cache(maxsize=256)
def _move_indices(length: int, horizon: int) -> NDArray[np.int64]:
    """``(K, L)`` index permutations: relocations and reversals touching positions < horizon.

    Cached per ``(length, horizon)``; the returned array is read-only.
    """
    pos = np.arange(length)
    h = min(horizon, length)
    grid_a, grid_b = np.meshgrid(np.arange(length), np.arange(length), indexing="ij")
    a, b = grid_a.ravel(), grid_b.ravel()
    keep = (a != b) & (np.minimum(a, b) < h)
    ra, rb = a[keep][:, None], b[keep][:, None]
    k = pos[None, :]
    reloc = k + ((ra < rb) & (k >= ra) & (k < rb)) - ((ra > rb) & (k > rb) & (k <= ra))
    reloc = np.where(k == rb, ra, reloc)
    keep2 = (a < b) & (a < h) & (b - a >= 2)
    ia, ib = a[keep2][:, None], b[keep2][:, None]
    rev = np.where((k >= ia) & (k <= ib), ia + ib - k, k)
    out = np.concatenate([reloc, rev], axis=0).astype(np.int64)
    out.setflags(write=False)
    return out


class ExpectedDistancePlanner(Planner):
    """Re-plans after every observation to minimise the expected distance to the n-th change.

    Args:
        horizon: local-search moves touch the first ``horizon`` positions of the plan.
        max_rounds: improving moves per decision.
        extra: VSG seed size beyond ``r`` (as VSG-Planner's ``n + 3``).
        tsp_config: TSP settings of the coverage seed at reset (the same tour as the
            ``coverage`` planner's with the same settings) and of the small seeds up to its
            exact-DP size.
        seed_kicks: the seeds planned at every decision above the DP size take the numpy
            search with this many kicks (deterministic), so re-planning stays fast.
    """

    name = "expected_distance"
    label = "expected distance (DeltaVSG)"
    colour = "#2ca02c"  # green
    needs = frozenset({Need.MODEL_PROBABILITIES})

    def __init__(
        self,
        horizon: int = 12,
        max_rounds: int = 50,
        extra: int = 3,
        tsp_config: TspConfig | None = None,
        seed_kicks: int = 10,
    ) -> None:
        super().__init__()
        if horizon < 1 or max_rounds < 0 or extra < 0 or seed_kicks < 0:
            raise ValueError("horizon must be >= 1; max_rounds, extra and seed_kicks >= 0")
        self.horizon = int(horizon)
        self.max_rounds = int(max_rounds)
        self.extra = int(extra)
        self.tsp_config = tsp_config or TspConfig(method="auto", ils_iterations=seed_kicks)
        if self.tsp_config.method == "auto":
            self._seed_config = TspConfig(
                method="heuristic",
                ils_iterations=int(seed_kicks),
                deterministic=True,
                seed=self.tsp_config.seed,
            )
        else:
            self._seed_config = self.tsp_config
        self._plan: list[int] = []
        self._p_node = np.zeros(1)
        self.last_expected: float = float("nan")

    # ------------------------------------------------------------------ helpers
    def _tsp(self, from_node: int, objects: NDArray[np.int64]) -> list[int]:
        problem = self.problem
        cfg = (
            self.tsp_config
            if objects.size <= self.tsp_config.exact_max_targets
            else self._seed_config
        )
        return plan_path(problem, from_node, objects, cfg)

    def _vsg_seed(
        self, from_node: int, left: NDArray[np.int64], r: int, p_node: NDArray[np.float64]
    ) -> list[int]:
        ranked = left[np.argsort(-p_node[left + 1], kind="stable")]
        head = ranked[: r + self.extra]
        first = self._tsp(from_node, head)
        rest = ranked[r + self.extra :]
        end = first[-1] + 1 if first else from_node
        return first + self._tsp(end, rest)

    def _ratio_seed(
        self, from_node: int, left: NDArray[np.int64], p_node: NDArray[np.float64]
    ) -> list[int]:
        dist = self.problem.distances
        remaining = list(left)
        out: list[int] = []
        cur = from_node
        while remaining:
            nodes = np.asarray(remaining) + 1
            score = p_node[nodes] / np.maximum(dist[cur, nodes], 1e-3)
            j = int(np.argmax(score))
            out.append(remaining.pop(j))
            cur = out[-1] + 1
        return out

    def _optimise(
        self,
        here: int,
        left: NDArray[np.int64],
        r: int,
        previous: list[int],
        p_node: NDArray[np.float64],
    ) -> tuple[list[int], float]:
        """The best visiting sequence of the objects ``left`` from node ``here`` for ``r``
        changes still to find, under the (M,) node probabilities ``p_node``: the seeds of the
        module doc, improved by local search. Returns (object indices, expected metres)."""
        if left.size == 0:
            return [], 0.0
        keep = set(int(x) for x in left)
        seeds = [
            [t for t in previous if t in keep],
            self._vsg_seed(here, left, r, p_node),
            self._ratio_seed(here, left, p_node),
        ]
        seq_nodes = np.asarray(seeds, dtype=np.int64) + 1  # (S, L)
        dist = self.problem.distances
        scores = expected_distance(dist, here, seq_nodes, p_node, r)
        best = seq_nodes[int(np.argmin(scores))]
        best_score = float(scores.min())
        if best.size > 1 and self.max_rounds > 0:
            moves = _move_indices(best.size, self.horizon)
            for _ in range(self.max_rounds):
                cands = best[moves]
                sc = expected_distance(dist, here, cands, p_node, r)
                j = int(np.argmin(sc))
                if sc[j] >= best_score - 1e-9:
                    break
                best, best_score = cands[j], float(sc[j])
        return [int(x) - 1 for x in best], best_score

    # ------------------------------------------------------------------ Planner API
    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        assert problem.change_probs is not None  # checked by reset()
        p = combine_change_probabilities(problem.change_probs, problem.has_state)
        self._p_node = np.concatenate([[0.0], p])
        self._plan = plan_path(problem, 0, problem.candidates, self.tsp_config)

    def _next_target(self, observation: Observation) -> int | None:
        problem = self.problem
        cand = problem.candidates
        left = cand[~observation.visited[cand]]
        if left.size == 0:
            return None
        r = problem.n_changes - observation.n_found
        self._plan, self.last_expected = self._optimise(
            observation.current_node, left, r, self._plan, self._p_node
        )
        return self._plan[0]


class ExpectedDistanceTrueProbPlanner(ExpectedDistancePlanner):
    """The expected-distance planner fed the generator's true probabilities. **Reads ground
    truth.**

    Bounds what perfect variability prediction is worth to :class:`ExpectedDistancePlanner`:
    ``expected_distance`` vs ``expected_distance_true_prob`` separates prediction error from
    planning error.
    """

    name = "expected_distance_true_prob"
    label = "expected distance (true probabilities)"
    colour = "#98df8a"  # light green: the bound of expected_distance
    needs = frozenset({Need.TRUE_PROBABILITIES})
