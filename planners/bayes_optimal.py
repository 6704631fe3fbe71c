"""The Bayes-optimal planner: the exact DP of :mod:`vsg_sim.planners.optimal` as a planner.

At reset it solves :func:`~vsg_sim.planners.optimal.optimal_policy_independent` on the
combined per-object change probabilities of the non-structural objects
(:func:`~vsg_sim.planners.base.combine_change_probabilities`, so the three variabilities and
the objects are treated as independent); at every decision it reads the state from the
observation (the candidates marked visited, the number of changes found: the episode loop may
mark objects sensed on the way) and goes to the DP's optimal next candidate. With the true
marginals of an independent change process and noiseless sensing on the planning matrix,
no planner that does not know the changes has a lower expected distance.

Above ``max_candidates`` the DP is not run (its cost doubles with every candidate: measured in
``benchmarks/bench_optimal.py``, docs/benchmark.md). The planner then either raises
:class:`TooManyCandidatesError` (``fallback=False``) or plays
:class:`~vsg_sim.planners.expected.ExpectedDistancePlanner`'s rule (``fallback=True``, the
default), and says so: :attr:`BayesOptimalPlanner.exact` after reset, and
``EpisodeTrace.info`` (``{"exact": False, "fallback": "expected_distance"}``), so a table
can keep exact and fallback episodes apart.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from vsg_sim.planners.base import (
    POSITION,
    Observation,
    PlanningProblem,
    RealisedChanges,
    combine_change_probabilities,
)
from vsg_sim.planners.expected import ExpectedDistancePlanner
from vsg_sim.planners.needs import Need
from vsg_sim.planners.optimal import (
    IndependentPolicy,
    ScenarioPolicy,
    optimal_policy_independent,
    optimal_policy_scenarios,
    prob_at_least,
)
from vsg_sim.planners.tsp import TspConfig

__all__ = [
    "DEFAULT_MAX_CANDIDATES",
    "BayesOptimalJointPlanner",
    "BayesOptimalPlanner",
    "BayesOptimalTrueProbPlanner",
    "TooManyCandidatesError",
]

#: Candidates up to which the planner runs the exact DP: one solve per reset, n = 3, on the
#: shared 2-core development machine 0.09 s and under 100 MB at 14 (16: 0.5 s, 18: 2.2 s and
#: 250 MB, 20: 10-13 s and 960 MB; ``benchmarks/bench_optimal.py --seed 0``).
DEFAULT_MAX_CANDIDATES = 14


class TooManyCandidatesError(ValueError):
    """The problem has more candidates than the planner solves exactly."""


class BayesOptimalPlanner(ExpectedDistancePlanner):
    """The Bayes-optimal policy for independent changes with the model's probabilities.

    Optimal for the model's beliefs (not for the world's: with miscalibrated probabilities
    other planners can drive less). Reads no ground truth.

    Args:
        max_candidates: run the exact DP up to this many non-structural objects.
        fallback: above ``max_candidates``, play ``expected_distance`` (named in
            ``episode_info``); ``False``: raise :class:`TooManyCandidatesError`.
        condition_on_at_least_n: condition the belief on at least ``n`` changes among the
            candidates (the benchmark plays only such trials); ignored where that event has
            probability 0.
        horizon, max_rounds, extra, tsp_config, seed_kicks: of the fallback, as
            :class:`~vsg_sim.planners.expected.ExpectedDistancePlanner`.
    """

    name = "bayes_optimal"
    label = "Bayes-optimal DP (DeltaVSG)"
    colour = "#bcbd22"  # olive
    needs = frozenset({Need.MODEL_PROBABILITIES})

    def __init__(
        self,
        max_candidates: int = DEFAULT_MAX_CANDIDATES,
        fallback: bool = True,
        condition_on_at_least_n: bool = True,
        horizon: int = 12,
        max_rounds: int = 50,
        extra: int = 3,
        tsp_config: TspConfig | None = None,
        seed_kicks: int = 10,
    ) -> None:
        super().__init__(horizon, max_rounds, extra, tsp_config, seed_kicks)
        if int(max_candidates) != max_candidates or max_candidates < 0:
            raise ValueError(f"max_candidates must be a non-negative integer, got {max_candidates}")
        self.max_candidates = int(max_candidates)
        self.fallback = bool(fallback)
        self.condition_on_at_least_n = bool(condition_on_at_least_n)
        #: After reset: the exact DP plays (False: the fallback does).
        self.exact = False
        #: After reset: the belief is conditioned on at least n changes.
        self.conditioned = False
        self.policy: IndependentPolicy | None = None
        self._candidates = np.zeros(0, dtype=np.int64)

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        assert problem.change_probs is not None  # checked by reset()
        cand = problem.candidates
        self._candidates = cand
        self.policy = None
        self.exact = cand.size <= self.max_candidates
        self.conditioned = False
        self.last_expected = float("nan")
        if not self.exact:
            if not self.fallback:
                raise TooManyCandidatesError(
                    f"planner {self.name!r}: {cand.size} candidates, more than max_candidates="
                    f"{self.max_candidates} of the exact DP; raise max_candidates (the DP "
                    "doubles in time and memory per candidate) or pass fallback=True"
                )
            super()._reset(problem, realised)
            return
        if cand.size == 0:
            return
        p = combine_change_probabilities(problem.change_probs, problem.has_state)[cand]
        n = problem.n_changes
        self.conditioned = self.condition_on_at_least_n and prob_at_least(p, n) > 0
        self.policy = optimal_policy_independent(
            problem.distances, cand + 1, p, n, condition_on_at_least_n=self.conditioned
        )
        self.last_expected = self.policy.expected

    def _next_target(self, observation: Observation) -> int | None:
        if not self.exact:
            return super()._next_target(observation)
        if self.policy is None:  # no candidates
            return None
        visited = observation.visited[self._candidates]  # the state is what was sensed
        values = self.policy.action_values(observation.current_node, visited, observation.n_found)
        if not np.isfinite(values).any():
            return None
        k = int(np.argmin(values))
        self.last_expected = float(values[k])
        return int(self._candidates[k])

    def episode_info(self) -> dict[str, Any]:
        """``exact``, ``fallback`` (``None`` or ``"expected_distance"``), ``conditioned`` and
        ``expected_distance`` (the DP's expected metres from the start; ``None`` when not
        exact)."""
        exact = self.exact
        return {
            "exact": exact,
            "fallback": None if exact else "expected_distance",
            "conditioned": self.conditioned if exact else None,
            "expected_distance": (
                self.policy.expected if exact and self.policy is not None else None
            ),
        }


class BayesOptimalTrueProbPlanner(BayesOptimalPlanner):
    """:class:`BayesOptimalPlanner` fed the generator's true probabilities. **Reads ground
    truth.**

    The ceiling of non-clairvoyant planners when the changes are independent with these
    marginals and the sensing is noiseless. The generator's changes are not independent
    (support cascades), so on its pairs this is the optimum of the independent model; the
    optimum of the generator's process is :func:`~vsg_sim.planners.optimal.
    optimal_policy_scenarios` on samples of it.
    """

    name = "bayes_optimal_true_prob"
    label = "Bayes-optimal DP (true probabilities)"
    colour = "#dbdb8d"  # light olive: the bound of bayes_optimal
    needs = frozenset({Need.TRUE_PROBABILITIES})


class BayesOptimalJointPlanner(BayesOptimalPlanner):
    """The Bayes-optimal policy for the generator's JOINT change law, from sampled futures.
    **Reads ground truth.**

    ``futures`` are K outcomes of the pair drawn from the generator's own change process
    (support cascades, riding along, doors: :func:`vsg_sim.synth.sample_outcomes`), which
    objects changed in a way that counts. At reset the planner solves
    :func:`~vsg_sim.planners.optimal.optimal_policy_scenarios` on them (conditioned on at least
    ``n`` changes) and plays it while some future agrees with what was sensed; the realised
    outcome is one more draw of the same law, so after a few observations it can differ from
    every sampled future. From then on it plays the independent DP on the futures' marginals
    (``info["belief_emptied"]`` counts such episodes). ``info["expected_distance"]`` is the
    joint law's optimum (the scenario DP's value; a Monte-Carlo estimate over K futures,
    optimistic for small K), the ceiling that correlations allow; the independent ceiling
    (:class:`BayesOptimalTrueProbPlanner`) ignores them.

    Args:
        futures: ``(K, N)`` bool over the problem's objects.
        max_candidates: run the DPs up to this many candidates (the scenario DP's memory grows
            with K: at 14 candidates and 128 futures about 0.4 GB).
        fallback, condition_on_at_least_n, horizon, ...: as :class:`BayesOptimalPlanner`.
    """

    name = "bayes_optimal_joint_true"
    label = "Bayes-optimal DP (true joint law)"
    colour = "#c49c94"  # light brown-pink: the joint-law bound
    needs = frozenset({Need.TRUE_FUTURES})

    def __init__(self, futures: Any = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if futures is None:
            raise ValueError(f"planner {self.name!r} needs futures (true_futures)")
        self.futures = np.asarray(futures, dtype=bool)
        if self.futures.ndim != 2 or self.futures.shape[0] == 0:
            raise ValueError(
                f"futures must have shape (K, N) with K >= 1, got {self.futures.shape}"
            )
        self.joint: ScenarioPolicy | None = None
        self.belief_emptied = False

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        if self.futures.shape[1] != problem.n_objects:
            raise ValueError(
                f"futures cover {self.futures.shape[1]} objects, the problem {problem.n_objects}"
            )
        # the marginals of the futures stand in for change_probs (the fallbacks read them)
        probs = np.zeros((problem.n_objects, 3))
        probs[:, POSITION] = self.futures.mean(axis=0)
        super()._reset(replace(problem, change_probs=probs, has_state=None), realised)
        self.joint = None
        self.belief_emptied = False
        cand = self._candidates
        outcomes = self.futures[:, cand]
        if self.exact and cand.size and (outcomes.sum(axis=1) >= problem.n_changes).any():
            self.joint = optimal_policy_scenarios(
                problem.distances, cand + 1, outcomes, problem.n_changes
            )

    def _next_target(self, observation: Observation) -> int | None:
        if self.joint is None or self.belief_emptied:
            return super()._next_target(observation)
        visited = observation.visited[self._candidates]
        changed = observation.changed[self._candidates]
        try:
            values = self.joint.action_values(observation.current_node, visited, changed)
        except ValueError:  # no sampled future agrees with what was sensed
            self.belief_emptied = True
            return super()._next_target(observation)
        if not np.isfinite(values).any():
            return None
        return int(self._candidates[int(np.argmin(values))])

    def episode_info(self) -> dict[str, Any]:
        """As :meth:`BayesOptimalPlanner.episode_info`, with ``expected_distance`` the joint
        law's optimum, ``independent_expected_distance`` the independent DP's on the futures'
        marginals, ``futures`` (K) and ``belief_emptied``."""
        info = super().episode_info()
        info["independent_expected_distance"] = info["expected_distance"]
        info["expected_distance"] = self.joint.expected if self.joint is not None else None
        info["futures"] = int(self.futures.shape[0])
        info["belief_emptied"] = self.belief_emptied
        return info
