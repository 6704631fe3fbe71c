"""Summary figures of a planner benchmark: distances to n changes, shares, speed-ups, savings.

A *trial* is one (scan pair, n) with every planner run from the same start pose. For planner p
and trial t, ``D[p, t]`` is the distance the base drove until the n-th change was found
(``nan`` when the planner did not find n). Figures, each over the trials where the planners
involved all succeeded:

* ``share_shorter(a, b)``: fraction of trials with ``D[a] < D[b]`` (ties counted apart);
* ``speedup_ratio(a, b)``: mean over trials of ``D[b] / D[a]`` (trials with ``D[a] = 0`` left
  out), and ``speedup_percent``: mean of ``1 - D[a] / D[b]`` (trials with ``D[b] = 0`` left
  out): the paper's "66% faster" has no stated formula, so both are given, plus the ratio of
  means ``1 - sum D[a] / sum D[b]``, the robust one;
* ``saving_fraction(p)``: ``sum_t (D[cov] - D[p]) / sum_t (D[cov] - D[oracle])``, the share of
  the possible saving planner p achieves (1 = as good as the oracle, 0 = as Coverage);
* 95% intervals: percentile intervals of a **scene-clustered** bootstrap
  (:class:`vsg_sim.stats.ClusterBootstrap`): each replicate draws the run's scenes with
  replacement and keeps all their trials, since trials of one scene (its pairs, the n of one
  pair) are correlated and resampling trials alone gave intervals 1.5-6 points too narrow. The
  replicates are drawn once per summary from the run's seeded generator and every figure is
  computed on the same ones, so the figures of different planners and their differences are
  paired. Why cluster-only and not two-stage, why percentile and not BCa: :mod:`vsg_sim.stats`.

Every function takes the whole trial table (one entry per trial, ``nan`` for a failure) and the
:class:`~vsg_sim.stats.ClusterBootstrap` over those trials.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vsg_sim.stats import ClusterBootstrap

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Bootstrap replicates of every interval of a summary.
REPLICATES = 2000


@dataclass(frozen=True)
class Estimate:
    """A figure with its 95% interval and the numbers of trials and scenes it rests on."""

    value: float
    low: float
    high: float
    trials: int
    scenes: int = 0

    def as_dict(self) -> dict[str, float | int | list[float | None]]:
        """``{"value", "ci95", "trials", "scenes"}``; an undefined bound (fewer than two
        scenes) is ``None``."""
        ci: list[float | None] = [x if math.isfinite(x) else None for x in (self.low, self.high)]
        return {"value": self.value, "ci95": ci, "trials": self.trials, "scenes": self.scenes}

    def __str__(self) -> str:
        return (
            f"{self.value:.3f} [{self.low:.3f}, {self.high:.3f}] "
            f"(n={self.trials}, scenes={self.scenes})"
        )


def bootstrap(
    statistic: Callable[[NDArray[np.int64]], float],
    resampling: ClusterBootstrap,
    mask: BoolArray | None = None,
) -> Estimate:
    """``statistic(indices)`` over the trials where ``mask`` holds, with its interval from
    ``resampling``'s replicates (``indices`` are positions into the masked trials)."""
    r = resampling.interval(statistic, mask)
    return Estimate(r.value, r.low, r.high, r.units, r.clusters)


def _both(a: FloatArray, b: FloatArray) -> BoolArray:
    return np.isfinite(a) & np.isfinite(b)


def share_shorter(
    a: FloatArray, b: FloatArray, resampling: ClusterBootstrap
) -> tuple[Estimate, float]:
    """(share of trials with a < b, share of ties), over trials where both succeeded."""
    ok = _both(a, b)
    x, y = a[ok], b[ok]
    est = bootstrap(lambda i: float(np.mean(x[i] < y[i] - 1e-9)), resampling, ok)
    ties = float(np.mean(np.abs(x - y) <= 1e-9)) if len(x) else float("nan")
    return est, ties


def speedups(a: FloatArray, b: FloatArray, resampling: ClusterBootstrap) -> dict[str, Estimate]:
    """Speed-up of planner a over planner b (b is the baseline, e.g. Coverage)."""
    ok = _both(a, b)
    pos_a = ok & (np.where(ok, a, 0.0) > 1e-9)
    pos_b = ok & (np.where(ok, b, 0.0) > 1e-9)
    ra, rb = a[pos_a], b[pos_a]
    pa, pb = a[pos_b], b[pos_b]
    x, y = a[ok], b[ok]

    def of_sums(i: NDArray[np.int64]) -> float:
        return float(1.0 - x[i].sum() / y[i].sum()) if y[i].sum() > 0 else float("nan")

    return {
        "ratio_mean": bootstrap(lambda i: float(np.mean(rb[i] / ra[i])), resampling, pos_a),
        "percent_mean": bootstrap(lambda i: float(np.mean(1.0 - pa[i] / pb[i])), resampling, pos_b),
        "percent_of_sums": bootstrap(of_sums, resampling, ok),
    }


def saving_fraction(
    planner: FloatArray, coverage: FloatArray, oracle: FloatArray, resampling: ClusterBootstrap
) -> Estimate:
    """``sum(D_cov - D_p) / sum(D_cov - D_oracle)`` over trials where all three succeeded."""
    ok = np.isfinite(planner) & np.isfinite(coverage) & np.isfinite(oracle)
    p, c, o = planner[ok], coverage[ok], oracle[ok]

    def stat(i: NDArray[np.int64]) -> float:
        possible = float((c[i] - o[i]).sum())
        return float((c[i] - p[i]).sum()) / possible if possible > 1e-9 else float("nan")

    return bootstrap(stat, resampling, ok)


def saving_fraction_difference(
    a: FloatArray,
    b: FloatArray,
    coverage: FloatArray,
    oracle: FloatArray,
    resampling: ClusterBootstrap,
) -> Estimate:
    """Share of the possible saving of a minus that of b: ``sum(D_b - D_a) / sum(D_cov -
    D_oracle)`` over trials where all four succeeded."""
    ok = np.isfinite(a) & np.isfinite(b) & np.isfinite(coverage) & np.isfinite(oracle)
    x, y, c, r = a[ok], b[ok], coverage[ok], oracle[ok]

    def diff(i: NDArray[np.int64]) -> float:
        possible = float((c[i] - r[i]).sum())
        if possible <= 1e-9:
            return float("nan")
        return float((y[i] - x[i]).sum()) / possible

    return bootstrap(diff, resampling, ok)


def paired_difference(a: FloatArray, b: FloatArray, resampling: ClusterBootstrap) -> Estimate:
    """Mean of ``D[b] - D[a]`` (metres a saves over b) over trials where both succeeded."""
    ok = _both(a, b)
    x, y = a[ok], b[ok]
    return bootstrap(lambda i: float(np.mean(y[i] - x[i])), resampling, ok)
