"""Synthetic planning problems on random points (for tests and fast benchmarks, no physics)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vsg_sim.planners.base import PlanningProblem, combine_change_probabilities

__all__ = ["SyntheticEpisode", "random_problem"]


@dataclass(frozen=True)
class SyntheticEpisode:
    """A random problem with its calibrated ground truth.

    Attributes:
        problem: ``change_probs`` are the (noisy) predictions.
        changed: ``(N,)`` bool, the drawn changes.
        true_probs: ``(N, 3)`` the true probabilities the changes were drawn from.
    """

    problem: PlanningProblem
    changed: NDArray[np.bool_]
    true_probs: NDArray[np.float64]


def random_problem(
    rng: np.random.Generator,
    n_objects: int = 40,
    n_changes: int = 3,
    *,
    size_m: float = 10.0,
    structural_fraction: float = 0.1,
    prob_noise: float = 0.0,
    detour: float = 1.0,
) -> SyntheticEpisode:
    """Random points in a ``size_m`` square, Euclidean distances times ``detour``.

    True per-object probabilities ``(N, 3)`` are drawn from Beta laws (most objects rarely
    change, a few often); the changed mask is drawn from them (calibrated Bernoulli). The
    planner-visible ``change_probs`` are the true ones with logit noise of std ``prob_noise``
    (0 = a perfectly calibrated predictor).
    """
    if n_objects < 1 or n_changes < 1:
        raise ValueError("n_objects and n_changes must be >= 1")
    pts = rng.uniform(0.0, size_m, size=(n_objects + 1, 2))
    dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1) * detour
    structural = rng.random(n_objects) < structural_fraction
    true = np.stack(
        [
            rng.beta(0.4, 4.0, n_objects),
            rng.beta(0.4, 3.0, n_objects),
            rng.beta(0.3, 5.0, n_objects),
        ],
        axis=1,
    )
    has_state = rng.random(n_objects) < 0.4
    p_any = combine_change_probabilities(true, has_state)
    changed = (rng.random(n_objects) < p_any) & ~structural
    if prob_noise > 0:
        logit = np.log(np.clip(true, 1e-6, 1 - 1e-6)) - np.log1p(-np.clip(true, 1e-6, 1 - 1e-6))
        noisy: NDArray[np.float64] = 1.0 / (
            1.0 + np.exp(-(logit + rng.normal(0, prob_noise, true.shape)))
        )
    else:
        noisy = true.copy()
    centroids = np.concatenate([pts[1:], np.zeros((n_objects, 1))], axis=1)
    problem = PlanningProblem(
        instance_ids=np.arange(1, n_objects + 1, dtype=np.int64),
        class_ids=rng.integers(0, 20, n_objects),
        centroids=centroids,
        structural=structural,
        distances=dist,
        n_changes=n_changes,
        change_probs=noisy,
        has_state=has_state,
        rng=np.random.default_rng(rng.integers(2**32)),
    )
    return SyntheticEpisode(problem, changed, true)
