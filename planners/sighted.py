"""The adaptive planner that knows how well it will see: detection forecast from the prior map.

A change counts only when the sensor reports it, and 21% of the true changes of the default
run are seen from no viewpoint (inside a cabinet, behind furniture). The robot can tell many of
them in advance from its own map: where the prior map leaves no line of sight from an object's
viewpoint to the object's probe points, the sensor will most likely report nothing there,
whatever happened (on the validation split, 10% of such changes were reported against 89% of
the others). :class:`~vsg_sim.planners.adaptive.AdaptivePlanner` with one detection
probability for all objects cannot use that; this planner gives every object its own,

    detection_i = rate[bin(line_of_sight_i)]

with ``line_of_sight_i`` the probe points visible from object i's viewpoint on the prior map
(:attr:`PlanningProblem.line_of_sight <vsg_sim.planners.base.PlanningProblem>`) and ``rate``
the share of true changes the sensor reported per bin on the TRAINING split
(:func:`fit_sight_detection`, met as ``Need.SIGHT_DETECTION``). Both the expected-distance
objective (an object's chance of being *found* changed is ``detection_i * p_i``) and the
cascade posterior (an unchanged reading of a poorly seen object says little) use it. The
model is the same as the adaptive planner's otherwise (searcher detection probabilities per
cell are the classical optimal-search setting: Stone, *Theory of Optimal Search*, 1975).

Registered as ``adaptive_sighted``: DeltaVSG's probabilities, the prior map's line of sight
and the training split's rates; no ground truth.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.adaptive import AdaptivePlanner
from vsg_sim.planners.base import PlanningProblem
from vsg_sim.planners.needs import Need

__all__ = [
    "SIGHT_BINS",
    "SightDetection",
    "SightedAdaptivePlanner",
    "fit_sight_detection",
    "sight_bin",
]

FloatArray = NDArray[np.float64]

#: Lower edges of the line-of-sight bins (probe points visible): 0, 1, 2, 3-4, 5 and more.
SIGHT_BINS: tuple[int, ...] = (0, 1, 2, 3, 5)


def sight_bin(line_of_sight: ArrayLike, bins: Sequence[int] = SIGHT_BINS) -> NDArray[np.int64]:
    """(N,) bin index of every object's line-of-sight count."""
    los = np.asarray(line_of_sight, dtype=np.int64)
    return np.asarray(np.searchsorted(np.asarray(bins), los, side="right") - 1, dtype=np.int64)


def fit_sight_detection(
    line_of_sight: Sequence[ArrayLike],
    changed: Sequence[ArrayLike],
    reported: Sequence[ArrayLike],
    bins: Sequence[int] = SIGHT_BINS,
) -> dict[str, Any]:
    """Per bin, the share of true changes the noiseless sensor reported, Laplace-smoothed.

    Args:
        line_of_sight: per pair, (N_t,) line-of-sight counts of its objects.
        changed: per pair, (N_t,) bool, the object truly changed (a kind that counts).
        reported: per pair, (N_t,) bool, the sensor at the object's viewpoint reported it.
        bins: lower edges of the bins.

    Returns:
        ``{"bins": [...], "rate": [...], "changes": [...], "reported": [...]}``, lists of one
        entry per bin.
    """
    if not (len(line_of_sight) == len(changed) == len(reported)) or not line_of_sight:
        raise ValueError("fit_sight_detection needs as many pairs of each array, at least one")
    k = len(bins)
    changes = np.zeros(k, dtype=np.int64)
    seen = np.zeros(k, dtype=np.int64)
    for los, ch, rep in zip(line_of_sight, changed, reported, strict=True):
        ch_b = np.asarray(ch, dtype=bool)
        b = sight_bin(los, bins)[ch_b]
        changes += np.bincount(b, minlength=k)
        seen += np.bincount(b, weights=np.asarray(rep, dtype=bool)[ch_b], minlength=k).astype(
            np.int64
        )
    rate = (seen + 1.0) / (changes + 2.0)
    return {
        "bins": [int(x) for x in bins],
        "rate": [round(float(r), 6) for r in rate],
        "changes": changes.tolist(),
        "reported": seen.tolist(),
    }


class SightDetection:
    """A validated :func:`fit_sight_detection` result, as the per-object forecast of a problem.

    Args:
        table: ``{"bins": [...], "rate": [...]}`` (increasing bins from 0, rates in (0, 1]).
        planner: the planner's name, for the error messages.
    """

    def __init__(self, table: dict[str, Any], planner: str) -> None:
        if not isinstance(table, dict):
            raise ValueError(
                f"planner {planner!r} needs detection_by_sight (fit_sight_detection on the "
                "training split)"
            )
        bins = np.asarray(table.get("bins", ()), dtype=np.int64)
        rate = np.asarray(table.get("rate", ()), dtype=np.float64)
        ok = bins.ndim == 1 and bins.size > 0 and bins[0] == 0 and (np.diff(bins) > 0).all()
        if not ok or rate.shape != bins.shape or not ((rate > 0) & (rate <= 1)).all():
            raise ValueError(
                "detection_by_sight must give increasing bins from 0 and one rate in (0, 1] "
                f"per bin, got {table!r}"
            )
        self.bins = tuple(int(b) for b in bins)
        self.rate = rate
        self.planner = planner

    def __call__(self, problem: PlanningProblem) -> FloatArray:
        """(N,) each object's detection probability."""
        if problem.line_of_sight is None:
            raise ValueError(
                f"planner {self.planner!r} needs problem.line_of_sight (the prior map's line of "
                "sight per object: VSGChangeDetectionEnv.line_of_sight)"
            )
        return np.asarray(self.rate[sight_bin(problem.line_of_sight, self.bins)])


class SightedAdaptivePlanner(AdaptivePlanner):
    """:class:`AdaptivePlanner` with a per-object detection probability forecast from the
    prior map's line of sight (module doc).

    Args:
        detection_by_sight: :func:`fit_sight_detection`'s result (its ``bins`` and ``rate``).
        **kwargs: as :class:`AdaptivePlanner` (``detection`` is replaced by the forecast).
    """

    name = "adaptive_sighted"
    label = "adaptive (DeltaVSG, cascades, line of sight)"
    colour = "#c5b0d5"  # light purple
    needs = frozenset({Need.MODEL_PROBABILITIES, Need.SIGHT_DETECTION})

    def __init__(self, detection_by_sight: dict[str, Any], **kwargs: Any) -> None:
        self.sight = SightDetection(detection_by_sight, self.name)
        super().__init__(**kwargs)

    def _detection(self, problem: PlanningProblem) -> FloatArray:
        return self.sight(problem)
