"""VSG-Planner (Looper et al.) and its variants fed with other probabilities.

Rule (the paper's): rank the non-structural objects by their combined change probability
(:func:`vsg_sim.planners.base.combine_change_probabilities`), visit the ``n + 3`` most likely along an
open TSP path from the start (the public code used ``n + 4`` by mistake), and if fewer than ``n``
changes were found, cover the remaining unvisited objects along a TSP path from where the robot
stands. Ties in the ranking are broken by object index (stable sort), so the rule is
deterministic.

Variants differ only in where the probabilities come from:

* ``vsg``: ``problem.change_probs`` = DeltaVSG's prediction on the prior map;
* ``class_prior``: per-class change frequencies of the training split (constructor);
* ``vsg_true_prob``: ``problem.change_probs`` = the generator's true probabilities (**reads
  ground truth**).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.base import (
    Observation,
    PlanningProblem,
    QueuePlanner,
    RealisedChanges,
    combine_change_probabilities,
    plan_path,
)
from vsg_sim.planners.needs import Need
from vsg_sim.planners.tsp import TspConfig

__all__ = ["ClassPriorPlanner", "VSGPlanner", "VSGTrueProbPlanner", "class_rate_table"]


class VSGPlanner(QueuePlanner):
    """TSP over the ``n + extra`` most likely changed objects, then coverage of the rest.

    Args:
        extra: how many objects beyond ``n`` the first TSP covers (paper: 3).
        tsp_config: TSP solver settings.
    """

    name = "vsg"
    label = "VSG-Planner (DeltaVSG)"
    colour = "#1f77b4"  # blue
    needs = frozenset({Need.MODEL_PROBABILITIES})

    def __init__(self, extra: int = 3, tsp_config: TspConfig | None = None) -> None:
        super().__init__()
        if int(extra) != extra or extra < 0:
            raise ValueError(f"extra must be a non-negative integer, got {extra!r}")
        self.extra = int(extra)
        self.tsp_config = tsp_config
        self.change_probability: NDArray[np.float64] = np.zeros(0)

    def probabilities(self, problem: PlanningProblem) -> NDArray[np.float64]:
        """``(N, 3)`` probabilities this variant ranks by (``problem.change_probs``, which
        :meth:`reset` checked)."""
        assert problem.change_probs is not None
        return problem.change_probs

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        probs = self.probabilities(problem)
        self.change_probability = combine_change_probabilities(probs, problem.has_state)
        cand = problem.candidates
        ranked = cand[np.argsort(-self.change_probability[cand], kind="stable")]
        head = ranked[: problem.n_changes + self.extra]
        self._queue = plan_path(problem, 0, head, self.tsp_config)

    def _refill(self, observation: Observation) -> list[int]:
        problem = self.problem
        cand = problem.candidates
        rest = cand[~observation.visited[cand]]
        return plan_path(problem, observation.current_node, rest, self.tsp_config)


def class_rate_table(
    class_rates: Mapping[int, Sequence[float]] | ArrayLike, class_ids: NDArray[np.int64]
) -> NDArray[np.float64]:
    """``(N, 3)`` per-object rates looked up from per-class rates.

    Args:
        class_rates: a mapping ``class id -> (3,)`` or an array ``(C, 3)`` indexed by class id.
        class_ids: ``(N,)`` class ids of the objects.

    Raises:
        KeyError: a class id has no rate.
    """
    if isinstance(class_rates, Mapping):
        out = np.zeros((class_ids.shape[0], 3), dtype=np.float64)
        missing = sorted({int(c) for c in class_ids} - {int(c) for c in class_rates})
        if missing:
            raise KeyError(f"class_rates has no entry for class ids {missing[:10]}")
        for i, c in enumerate(class_ids):
            out[i] = np.asarray(class_rates[int(c)], dtype=np.float64)
        return out
    table = np.asarray(class_rates, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] != 3:
        raise ValueError(f"class_rates must be (C, 3), got shape {table.shape}")
    if class_ids.size and (class_ids.min() < 0 or class_ids.max() >= table.shape[0]):
        raise KeyError(
            f"class ids up to {int(class_ids.max())} but class_rates has {table.shape[0]} rows"
        )
    return table[class_ids]


class ClassPriorPlanner(VSGPlanner):
    """VSG-Planner's rule with per-class change frequencies (from the training split).

    Args:
        class_rates: ``class id -> (p_state, p_position, p_instance)`` mapping, or ``(C, 3)``.
        extra: as :class:`VSGPlanner`.
        tsp_config: TSP solver settings.
    """

    name = "class_prior"
    label = "VSG-Planner (class prior)"
    colour = "#ff7f0e"  # orange
    needs = frozenset({Need.CLASS_RATES})

    def __init__(
        self,
        class_rates: Mapping[int, Sequence[float]] | ArrayLike,
        extra: int = 3,
        tsp_config: TspConfig | None = None,
    ) -> None:
        super().__init__(extra, tsp_config)
        self.class_rates = class_rates

    def probabilities(self, problem: PlanningProblem) -> NDArray[np.float64]:
        rates = class_rate_table(self.class_rates, problem.class_ids)
        if not np.isfinite(rates).all() or (rates < 0).any() or (rates > 1).any():
            raise ValueError("class_rates must be probabilities in [0, 1]")
        return rates


class VSGTrueProbPlanner(VSGPlanner):
    """VSG-Planner fed the generator's true probabilities. **Reads ground truth.**

    Separates prediction error from planning error: ``vsg`` vs ``vsg_true_prob``.
    """

    name = "vsg_true_prob"
    label = "VSG-Planner (true probabilities)"
    colour = "#aec7e8"  # light blue: the bound of vsg
    needs = frozenset({Need.TRUE_PROBABILITIES})
