"""Adaptive expected-distance planner: change probabilities updated after every observation.

:class:`ExpectedDistancePlanner` treats the objects' changes as independent, so what it sees
never changes what it expects of the objects it has not visited. In a real room they are not
independent, and a robot knows two reasons why from its prior map and its past:

* **support cascades.** An object that stands or lies on, hangs on or is inside a movable
  support rides along when the support is moved and goes when it is removed. Seeing the support
  moved or gone makes its load's change almost certain; seeing one of the load unchanged rules
  the support's move or removal out.
* **scene activity.** Some rooms are busier than the predictor can tell from the map. A per-scene
  offset ``b`` on the logits of every object's change, with a prior ``pi(b)`` over a grid fitted
  on the TRAINING split (:func:`fit_activity_prior`: how far the true outcomes of training pairs
  lie from the model's predictions), is updated by Bayes' rule from every sensed outcome.

Model (per group = a support ``g`` and the objects ``c`` that rest on it; lone objects are
groups of one). From the predicted marginals, with ``m`` the probability of a move or removal,
``s`` of a state change and ``m_c = 1 - (1 - m_own_c)(1 - m_g)`` for a load object::

    M_g ~ Bernoulli(sigma(logit m_g + b))                 the support moves or goes
    change_g = M_g or S_g,  S_g ~ Bernoulli(sigma(logit s_g + b))
    change_c = M_g or own_c, own_c ~ Bernoulli(sigma(logit(1 - (1 - a_c) / (1 - m_g)) + b))
    a sensed change is reported with probability ``detection``

The posterior over ``(b, M_g)`` given every sensed outcome is exact (a grid over ``b``, two
states per group, load objects independent given ``M_g``); the predictive change probability of
every unvisited object then replaces the prior one in the expected-distance objective, and the
planner re-plans as :class:`ExpectedDistancePlanner` does.

Inputs are arrays only: the predicted ``(N, 3)`` probabilities and ``PlanningProblem.supports``
((N,) index of each object's support among the problem's objects, -1 for none).

Registered as ``adaptive`` (cascades; without an activity prior the offset stays at 0) and
``adaptive_activity`` (cascades and the activity posterior, its prior required). Measured on
the benchmark (README), the activity update adds nothing over the cascades: the prior fitted on
the training split mostly recalibrates (its mass sits below 0: the combined probabilities of
the model run high), and the per-scene spread left is small.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.base import (
    INSTANCE,
    POSITION,
    STATE,
    Observation,
    PlanningProblem,
    RealisedChanges,
)
from vsg_sim.planners.expected import ExpectedDistancePlanner
from vsg_sim.planners.needs import Need
from vsg_sim.planners.tsp import TspConfig

__all__ = [
    "DEFAULT_ACTIVITY_GRID",
    "AdaptiveActivityPlanner",
    "AdaptivePlanner",
    "fit_activity_prior",
]

FloatArray = NDArray[np.float64]

#: Logit offsets of the per-scene activity grid.
DEFAULT_ACTIVITY_GRID: FloatArray = np.linspace(-2.0, 2.0, 9)
_EPS = 1e-6


def _logit(p: FloatArray) -> FloatArray:
    q = np.clip(p, _EPS, 1.0 - _EPS)
    return np.asarray(np.log(q) - np.log1p(-q))


def _shifted(p: FloatArray, offsets: FloatArray) -> FloatArray:
    """(K, N) ``sigmoid(logit p + b_k)`` for (N,) ``p`` and (K,) offsets."""
    return np.asarray(1.0 / (1.0 + np.exp(-(_logit(p)[None, :] + offsets[:, None]))))


def fit_activity_prior(
    predicted: list[FloatArray],
    outcomes: list[NDArray[np.bool_]],
    offsets: ArrayLike = DEFAULT_ACTIVITY_GRID,
    iterations: int = 200,
) -> FloatArray:
    """Weights ``pi`` (K,) of the activity offsets, by EM over training pairs.

    Args:
        predicted: per pair, (N_t,) predicted change probabilities of its objects.
        outcomes: per pair, (N_t,) bool, the object truly changed (a kind that counts).
        offsets: (K,) logit offsets of the grid.
        iterations: EM rounds.

    Returns:
        (K,) weights summing to 1: the distribution of a pair's activity offset beyond what
        the model predicted.
    """
    b = np.asarray(offsets, dtype=np.float64)
    if not predicted or len(predicted) != len(outcomes):
        raise ValueError("fit_activity_prior needs as many outcome arrays as prediction arrays")
    loglik = np.zeros((len(predicted), b.size))
    for t, (p, y) in enumerate(zip(predicted, outcomes, strict=True)):
        q = np.clip(_shifted(np.asarray(p, dtype=np.float64), b), _EPS, 1 - _EPS)
        yy = np.asarray(y, dtype=bool)
        loglik[t] = np.where(yy[None, :], np.log(q), np.log1p(-q)).sum(axis=1)
    pi = np.full(b.size, 1.0 / b.size)
    for _ in range(iterations):
        post = loglik + np.log(pi)[None, :]
        post = np.exp(post - post.max(axis=1, keepdims=True))
        post /= post.sum(axis=1, keepdims=True)
        pi = np.maximum(post.mean(axis=0), 1e-12)
        pi /= pi.sum()
    return np.asarray(pi)


class AdaptivePlanner(ExpectedDistancePlanner):
    """Ours: expected-distance re-planning on probabilities updated after each observation.

    Args:
        activity_offsets: (K,) logit offsets of the per-scene activity grid.
        activity_weights: (K,) prior weights (:func:`fit_activity_prior` on the training
            split); ``None``: no activity update (all mass on offset 0).
        detection: probability that the sensor reports a change that happened (changes hidden
            from the viewpoint are missed); unchanged readings are weighed accordingly.
        cascades: use ``problem.supports`` (off: activity only).
        horizon, max_rounds, extra, tsp_config, seed_kicks: as :class:`ExpectedDistancePlanner`.
    """

    name = "adaptive"
    label = "adaptive (DeltaVSG, cascades)"
    colour = "#d62728"  # red
    needs = frozenset({Need.MODEL_PROBABILITIES})

    def __init__(
        self,
        activity_offsets: ArrayLike = DEFAULT_ACTIVITY_GRID,
        activity_weights: ArrayLike | None = None,
        detection: float = 1.0,
        cascades: bool = True,
        horizon: int = 12,
        max_rounds: int = 50,
        extra: int = 3,
        tsp_config: TspConfig | None = None,
        seed_kicks: int = 10,
    ) -> None:
        super().__init__(horizon, max_rounds, extra, tsp_config, seed_kicks)
        offsets = np.asarray(activity_offsets, dtype=np.float64)
        if offsets.ndim != 1 or offsets.size == 0 or not np.isfinite(offsets).all():
            raise ValueError("activity_offsets must be a non-empty 1-D array of finite numbers")
        if activity_weights is None:
            weights = (np.abs(offsets) == np.abs(offsets).min()).astype(np.float64)
        else:
            weights = np.asarray(activity_weights, dtype=np.float64)
        if weights.shape != offsets.shape or (weights < 0).any() or weights.sum() <= 0:
            raise ValueError(
                f"activity_weights must be {offsets.shape} non-negative weights, got {weights!r}"
            )
        if not 0.0 < detection <= 1.0:
            raise ValueError(f"detection must be in (0, 1], got {detection}")
        self.offsets = offsets
        self.log_prior = np.log(np.maximum(weights / weights.sum(), 1e-300))
        self.detection = float(detection)
        self.cascades = bool(cascades)
        self.posterior_activity: FloatArray = np.exp(self.log_prior)

    # ------------------------------------------------------------------ the model
    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        super()._reset(problem, realised)
        probs = problem.change_probs
        if probs is None:  # checked by the parent; kept for type narrowing
            raise ValueError(f"planner {self.name!r} needs problem.change_probs")
        n = problem.n_objects
        has_state = np.ones(n, dtype=bool) if problem.has_state is None else problem.has_state
        s = probs[:, STATE] * has_state
        m = 1.0 - (1.0 - probs[:, POSITION]) * (1.0 - probs[:, INSTANCE])
        a = 1.0 - (1.0 - s) * (1.0 - m)
        sup = np.full(n, -1, dtype=np.int64)
        if self.cascades and problem.supports is not None:
            sup = problem.supports.copy()
            # only one level (a support's own support is ignored) and no self-support
            sup[(sup >= 0) & (sup == np.arange(n))] = -1
            sup[(sup >= 0) & (problem.supports[np.maximum(sup, 0)] >= 0)] = -1
            sup[(sup >= 0) & problem.structural[np.maximum(sup, 0)]] = -1
        is_support = np.zeros(n, dtype=bool)
        is_support[sup[sup >= 0]] = True
        # group of every object: its support's index, a support's own index, or itself
        self._group = np.where(sup >= 0, sup, np.arange(n))
        self._members = np.zeros((n, n))  # [group slot, object] = 1 when the object is in it
        self._members[self._group, np.arange(n)] = 1.0
        self._load = sup >= 0
        self._has_group = is_support
        b = self.offsets
        # (K, N) under each offset: the support's M, its own state, a load object's own change
        self._m = _shifted(m, b)
        self._s = _shifted(s, b)
        own = np.where(
            self._load, 1.0 - (1.0 - a) / np.maximum(1.0 - m[np.maximum(sup, 0)], _EPS), a
        )
        self._own = _shifted(np.clip(own, 0.0, 1.0), b)
        self._a = _shifted(a, b)  # lone objects
        self._det = self._detection(problem)
        self._seen = -1  # number of visits the probabilities were last updated for

    def _detection(self, problem: PlanningProblem) -> FloatArray:
        """(N,) probability that the sensor reports a change of each object that happened."""
        return np.full(problem.n_objects, self.detection)

    def _predictive(self, observation: Observation) -> FloatArray:
        """(N,) probability that each object's change would be reported, given what was seen.

        Groups are indexed by object: a support's group is its own index, a load object
        belongs to its support's, a lone object is a group of one (its ``M`` is always 0);
        the slots of load objects hold no group.
        """
        det = self._det
        load, support = self._load, self._has_group
        # P(change | M = 0, b) and P(change | M = 1, b), each (K, N)
        q0 = np.where(load[None, :], self._own, np.where(support[None, :], self._s, self._a))
        q1 = np.where((load | support)[None, :], 1.0, self._a)
        q = np.stack([q0, q1])  # (2, K, N)
        like = np.where(observation.changed[None, None, :], det * q, 1.0 - det * q)
        like = np.where(observation.visited[None, None, :], like, 1.0)
        # log P(what its members showed | M, b) per group slot: (2, K, N)
        loglik = np.log(np.maximum(like, 1e-300)) @ self._members.T
        prior_m = np.where(support[None, :], self._m, 0.0)  # (K, N), 0 for lone objects
        with np.errstate(divide="ignore"):
            joint = loglik + np.stack([np.log1p(-prior_m), np.log(prior_m)])
        joint[:, :, load] = np.array([0.0, -np.inf])[:, None, None]  # no group in these slots
        group_ll = np.logaddexp(joint[0], joint[1])  # (K, N)
        log_w = self.log_prior + group_ll.sum(axis=1)  # (K,) activity posterior, unnormalised
        w = np.exp(log_w - log_w.max())
        w /= w.sum()
        self.posterior_activity = w
        post_m = np.exp(joint[1] - group_ll)[:, self._group]  # (K, N) P(M = 1 | seen, b)
        pred = (1.0 - post_m) * q0 + post_m * q1
        return np.asarray(det * (w @ pred))

    def _next_target(self, observation: Observation) -> int | None:
        self._p_node = np.concatenate([[0.0], self._predictive(observation)])
        return super()._next_target(observation)


class AdaptiveActivityPlanner(AdaptivePlanner):
    """:class:`AdaptivePlanner` that also updates a per-scene activity offset; its prior
    ``activity_weights`` (fitted on the training split) is required."""

    name = "adaptive_activity"
    label = "adaptive (cascades, scene activity)"
    colour = "#e377c2"  # pink
    needs = frozenset({Need.MODEL_PROBABILITIES, Need.ACTIVITY_PRIOR})

    def __init__(self, activity_weights: ArrayLike, **kwargs: Any) -> None:
        if activity_weights is None:
            raise ValueError(
                f"planner {self.name!r} needs activity_weights (fit_activity_prior on the "
                "training split)"
            )
        super().__init__(activity_weights=activity_weights, **kwargs)
