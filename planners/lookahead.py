"""One-step lookahead over the adaptive planner: a rollout policy that values what it will see.

:class:`~vsg_sim.planners.adaptive.AdaptivePlanner` re-plans after every observation, but
each plan is an *open* sequence scored as if nothing it sees on the way changed its beliefs
(the expected-distance objective under the current posterior marginals). Under the cascade
model the beliefs do change: seeing a support moved makes its load's change almost certain,
seeing it in place makes it unlikely. An open sequence cannot value that information.

This planner scores a few candidate next targets ``c`` by one step of the Bellman recursion
with the adaptive planner's optimised open plan as the cost-to-go (a rollout with the open
plan as the base policy, Bertsekas, *Rollout, Policy Iteration, and Distributed
Reinforcement Learning*, 2020, ch. 2)::

    Q(c) = d(here, c)
           + P(c reported changed)     * V(c, r - 1 | seen c changed)
           + P(c reported unchanged)   * V(c, r     | seen c unchanged)

``V(node, r | seen)`` is the expected distance of the best open plan from ``node`` for the
``r`` changes still to find, under the posterior after ``seen`` (exact for the cascade model,
:meth:`AdaptivePlanner._predictive`); ``V = 0`` once ``r = 0``. The adaptive planner's own
first target is always among the candidates, and after seeing its outcome the re-optimised
plan is never worse (in the model's expectation) than the rest of the open plan it came from
(that rest is one of the seeds), so ``Q`` of that target is at most the open plan's value: the
lookahead can only pick a target it expects to be better (the rollout improvement property,
here in the planner's own model; measured in the benchmark, README).

Candidates: the first ``width`` objects of the open plan (2, chosen on the validation split:
widths 2, 4 and 8 were level there, 2 is the cheapest), plus the best by the ``p / d`` ratio and
the most likely unvisited object. Each costs two plan optimisations.

Registered as ``lookahead`` (DeltaVSG's probabilities; no ground truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.planners.adaptive import AdaptivePlanner
from vsg_sim.planners.base import Observation, PlanningProblem, RealisedChanges
from vsg_sim.planners.needs import Need
from vsg_sim.planners.sighted import SightDetection
from vsg_sim.planners.tsp import TspConfig

__all__ = ["LookaheadPlanner", "SightedLookaheadPlanner"]


class LookaheadPlanner(AdaptivePlanner):
    """Adaptive planner with a one-step lookahead over its next target (module doc).

    Args:
        width: how many first objects of the open plan are scored (>= 1).
        detection, cascades, horizon, max_rounds, extra, tsp_config, seed_kicks: as
            :class:`~vsg_sim.planners.adaptive.AdaptivePlanner` (no activity update).
    """

    name = "lookahead"
    label = "lookahead (DeltaVSG, cascades)"
    colour = "#ff9896"  # light red: a variant of adaptive
    needs = frozenset({Need.MODEL_PROBABILITIES})

    def __init__(
        self,
        width: int = 2,
        detection: float = 1.0,
        cascades: bool = True,
        horizon: int = 12,
        max_rounds: int = 50,
        extra: int = 3,
        tsp_config: TspConfig | None = None,
        seed_kicks: int = 10,
    ) -> None:
        super().__init__(
            detection=detection,
            cascades=cascades,
            horizon=horizon,
            max_rounds=max_rounds,
            extra=extra,
            tsp_config=tsp_config,
            seed_kicks=seed_kicks,
        )
        if int(width) != width or width < 1:
            raise ValueError(f"width must be a positive integer, got {width!r}")
        self.width = int(width)
        #: Decisions where the lookahead changed the open plan's first target.
        self.switches = 0
        #: At the last decision: the open plan's first target and ``Q`` of every candidate.
        self.open_first: int | None = None
        self.last_q: dict[int, float] = {}

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        super()._reset(problem, realised)
        self.switches = 0

    def _candidates(self, left: NDArray[np.int64], here: int) -> list[int]:
        """The targets scored: the plan's first ``width``, the best ``p / d`` and the most
        likely object (object indices, no repeats, the plan's first target first)."""
        out = list(self._plan[: self.width])
        p = self._p_node[left + 1]
        ratio = p / np.maximum(self.problem.distances[here, left + 1], 1e-3)
        for extra in (int(left[int(np.argmax(ratio))]), int(left[int(np.argmax(p))])):
            if extra not in out:
                out.append(extra)
        return out

    def _q_value(self, observation: Observation, target: int, r: int) -> float:
        """``Q(target)`` of the module doc, in metres."""
        here = observation.current_node
        cand = self.problem.candidates
        step = float(self.problem.distances[here, target + 1])
        p_change = float(self._p_node[target + 1])
        rest = [t for t in self._plan if t != target]
        value = step
        for changed, weight in ((True, p_change), (False, 1.0 - p_change)):
            if weight <= 0.0 or (changed and r == 1):
                continue
            seen = observation.after_visit(target, changed, step)
            left = cand[~seen.visited[cand]]
            p_node = np.concatenate([[0.0], self._predictive(seen)])
            _, cost = self._optimise(target + 1, left, r - int(changed), rest, p_node)
            value += weight * cost
        return value

    def _next_target(self, observation: Observation) -> int | None:
        first = super()._next_target(observation)  # the open plan under the posterior
        self.open_first, self.last_q = first, {}
        if first is None or len(self._plan) == 1:
            return first
        p_node, plan, activity = self._p_node, list(self._plan), self.posterior_activity
        cand = self.problem.candidates
        left = cand[~observation.visited[cand]]
        r = self.problem.n_changes - observation.n_found
        scored = [(self._q_value(observation, c, r), i, c) for i, c in
                  enumerate(self._candidates(left, observation.current_node))]  # fmt: skip
        self._p_node, self.posterior_activity = p_node, activity  # undo the hypotheticals
        self.open_first, self.last_q = first, {c: q for q, _, c in scored}
        _, _, best = min(scored)  # ties: the earlier candidate, the open plan's first first
        if best != first:
            self.switches += 1
            self._plan = [best] + [t for t in plan if t != best]
        return best


class SightedLookaheadPlanner(LookaheadPlanner):
    """:class:`LookaheadPlanner` with the line-of-sight detection forecast of
    :class:`~vsg_sim.planners.sighted.SightedAdaptivePlanner`.

    Args:
        detection_by_sight: the training split's rates per line-of-sight bin.
        **kwargs: as :class:`LookaheadPlanner`.
    """

    name = "lookahead_sighted"
    label = "lookahead (DeltaVSG, cascades, line of sight)"
    colour = "#9edae5"  # light cyan
    needs = frozenset({Need.MODEL_PROBABILITIES, Need.SIGHT_DETECTION})

    def __init__(self, detection_by_sight: dict[str, Any], **kwargs: Any) -> None:
        self.sight = SightDetection(detection_by_sight, self.name)
        super().__init__(**kwargs)

    def _detection(self, problem: PlanningProblem) -> NDArray[np.float64]:
        return self.sight(problem)
