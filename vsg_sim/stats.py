"""A paired, cluster-level bootstrap for results that come in clusters (trials of one scene).

The trials of one scene are not independent: the same room, often the same reference scan and
start pose, several n of one pair. Resampling trials as if they were independent makes every
interval too narrow (on the default benchmark run 442 trials come from 94 pairs of 45 scenes).
:class:`ClusterBootstrap` resamples the clusters instead.

**The scheme: cluster-only** (``scheme="cluster"``, the default; Davison & Hinkley 1997,
section 3.8, strategy 1; Field & Welsh 2007): each replicate draws as many scenes as there
are, with replacement, and keeps every trial of each drawn scene. Under the random-effects
model ``y = mu + b_scene + e`` with ``a`` scenes of ``m`` trials, its variance of a mean is
``(a - 1) / a * (var_b + var_e / m) / a``, the true variance up to ``(a - 1) / a``: a scene's
mean already carries its trials' noise. The two-stage scheme (``scheme="two-stage"``:
then resample the trials within each drawn scene) counts that within-scene noise a second
time, ``+ (m - 1) / m * var_e / (a m)``: it is conservative, up to sqrt(2) too wide when
scenes are not correlated at all (``tests/benchmark/test_metrics.py`` measures both). With 45
scenes the first stage alone is enough, so the figures use cluster-only; ``two-stage`` stays
for comparison.

**The interval: percentile** (2.5% and 97.5% of the replicates for 95%). Not BCa: its
acceleration would need a leave-one-scene-out jackknife and its bias correction breaks on the
benchmark's discrete and degenerate statistics (shares with ties, the oracle's saving of
exactly 1 in every replicate).

**Paired**: the replicates are drawn once, as index arrays into the whole table of trials, and
every statistic is evaluated on the same replicates, so figures of different planners, and
their differences, rest on the same resampled scenes. A statistic over a subset of the trials
(those where the planners involved succeeded: ``mask``) sees each replicate restricted to it.
With fewer than two clusters in that subset there is no between-scene variation to estimate:
the interval is ``nan``.

**Intervals from replicates** (:func:`difference_interval`, :func:`bca_levels`): the learning
side makes its own paired scene-bootstrap replicates (every copy of a scene draws its own
outcomes, :mod:`vsg_sim.learning.expected`) and reads the interval of a difference from them:
BCa (bias from the replicates, acceleration from a leave-one-scene-out jackknife) where the
jackknife values are given, else percentile; ``basic`` only to compare with.

numpy and scipy only; nothing of the project, so every part of it may import this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri

IntArray = NDArray[np.int64]
Statistic = Callable[[IntArray], float]

#: Resampling schemes: scenes only (the default), or scenes and then trials within them.
SCHEMES = ("cluster", "two-stage")
_DESCRIPTION = {
    "cluster": "percentile, {unit}-clustered bootstrap ({unit}s resampled, all their "
    "{observation}s kept)",
    "two-stage": "percentile, {unit}-clustered two-stage bootstrap ({unit}s, then "
    "{observation}s within)",
}


@dataclass(frozen=True)
class Interval:
    """A statistic, its percentile interval, and how many units and clusters it rests on."""

    value: float
    low: float
    high: float
    units: int
    clusters: int


class ClusterBootstrap:
    """Replicates of a cluster bootstrap over ``len(clusters)`` units, drawn once with ``rng``.

    Args:
        clusters: the cluster of every unit (e.g. the scene id of every trial), any hashables.
        rng: the generator of every draw (the run's seeded one: the same seed, the same
            intervals).
        replicates: bootstrap replicates.
        scheme: ``"cluster"`` (clusters only) or ``"two-stage"`` (then units within).
        level: coverage of the intervals.
        unit: what a cluster is, for the record (``"scene"``).
        observation: what a unit is, for the record (``"trial"``, ``"episode"``).
    """

    def __init__(
        self,
        clusters: Sequence[Hashable] | NDArray[np.generic],
        rng: np.random.Generator,
        replicates: int = 2000,
        scheme: str = "cluster",
        level: float = 0.95,
        unit: str = "scene",
        observation: str = "trial",
    ) -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
        if isinstance(replicates, bool) or not isinstance(replicates, int) or replicates < 1:
            raise ValueError(f"replicates must be an int >= 1, got {replicates!r}")
        if not 0.0 < level < 1.0:
            raise ValueError(f"level must lie in (0, 1), got {level!r}")
        labels = list(clusters)
        first: dict[Hashable, int] = {}
        codes = np.array([first.setdefault(c, len(first)) for c in labels], dtype=np.int64)
        self.codes = codes
        self.scheme = scheme
        self.level = level
        self.unit = unit
        self.observation = observation
        self.replicates = self._draw(codes, len(first), rng, replicates)

    def _draw(
        self, codes: IntArray, num_clusters: int, rng: np.random.Generator, replicates: int
    ) -> list[IntArray]:
        """``replicates`` index arrays into the units (every drawn cluster's units in turn)."""
        if num_clusters == 0:
            return []
        order = np.argsort(codes, kind="stable")
        sizes = np.bincount(codes, minlength=num_clusters)
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        out = []
        for _ in range(replicates):
            picks = rng.integers(0, num_clusters, num_clusters)
            size = sizes[picks]
            first = np.repeat(starts[picks], size)
            if self.scheme == "cluster":
                offset = np.arange(size.sum()) - np.repeat(np.cumsum(size) - size, size)
            else:
                offset = np.floor(rng.random(size.sum()) * np.repeat(size, size)).astype(np.int64)
            out.append(order[first + offset])
        return out

    @property
    def clusters(self) -> int:
        return len(np.unique(self.codes))

    @property
    def units(self) -> int:
        return len(self.codes)

    def interval(self, statistic: Statistic, mask: NDArray[np.bool_] | None = None) -> Interval:
        """``statistic`` with its percentile interval, over the units where ``mask`` holds.

        ``statistic(indices)`` reads positions into the masked units (``0 .. mask.sum() - 1``,
        in the units' order): ``statistic(np.arange(k))`` is the figure itself. Replicates
        whose statistic is not finite (e.g. a ratio with a zero denominator) are left out."""
        if mask is None:
            mask = np.ones(self.units, dtype=bool)
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.units,):
            raise ValueError(f"mask has shape {mask.shape}, the bootstrap {self.units} units")
        chosen = np.flatnonzero(mask)
        k = len(chosen)
        clusters = len(np.unique(self.codes[chosen]))
        if k == 0:
            return Interval(float("nan"), float("nan"), float("nan"), 0, 0)
        value = float(statistic(np.arange(k)))
        if clusters < 2:
            return Interval(value, float("nan"), float("nan"), k, clusters)
        position = np.full(self.units, -1, dtype=np.int64)
        position[chosen] = np.arange(k)
        draws = []
        for replicate in self.replicates:
            sub = position[replicate]
            sub = sub[sub >= 0]
            draws.append(float(statistic(sub)) if sub.size else float("nan"))
        finite = np.array(draws, dtype=float)
        finite = finite[np.isfinite(finite)]
        if finite.size == 0:
            return Interval(value, float("nan"), float("nan"), k, clusters)
        tail = 100.0 * (1.0 - self.level) / 2.0
        low, high = np.percentile(finite, [tail, 100.0 - tail])
        return Interval(value, float(low), float(high), k, clusters)

    def describe(self) -> dict[str, str | int | float]:
        """What a results file records about its intervals."""
        return {
            "method": _DESCRIPTION[self.scheme].format(
                unit=self.unit, observation=self.observation
            ),
            "unit": self.unit,
            "clusters": self.clusters,
            f"{self.observation}s": self.units,
            "replicates": len(self.replicates),
            "level": self.level,
            "paired": "every figure on the same replicates",
        }


def mean_difference(
    a: NDArray[np.float64], b: NDArray[np.float64], bootstrap: ClusterBootstrap
) -> Interval:
    """Mean of ``a - b`` over the units where both are finite, paired on the same replicates."""
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    return bootstrap.interval(lambda i: float(np.mean(d[i])), ok)


def mean_of(values: NDArray[np.float64], bootstrap: ClusterBootstrap) -> Interval:
    """Mean of ``values`` over the units where it is finite (e.g. a share of 0 / 1 outcomes)."""
    ok = np.isfinite(values)
    v = values[ok]
    return bootstrap.interval(lambda i: float(np.mean(v[i])), ok)


__all__ = ["SCHEMES", "ClusterBootstrap", "Interval", "mean_difference", "mean_of"]


# --- intervals from paired replicates ----------------------------------------------------

FloatArray = NDArray[np.float64]

#: Interval methods of :func:`difference_interval` ("basic" only to compare with).
INTERVAL_METHODS: tuple[str, ...] = ("bca", "percentile", "basic")
#: The resampled unit of every bootstrap of the learning side.
UNIT = "scene"


def seed_mean(values: Sequence[FloatArray] | FloatArray) -> FloatArray:
    """(B,) the mean over training seeds of per-seed replicates ((B,) or a list of them)."""
    return np.asarray(np.mean(np.atleast_2d(np.asarray(values, dtype=np.float64)), axis=0))


def bca_levels(
    replicates: FloatArray, point: float, jackknife: FloatArray, level: float = 0.95
) -> tuple[float, float, float, float]:
    """(lower level, upper level, z0, acceleration) of the BCa interval (Efron 1987): the
    replicate quantiles to read. ``z0`` is the normal quantile of the share of replicates below
    ``point`` (ties counted half, clipped to [0.5 / B, 1 - 0.5 / B]); the acceleration is
    ``sum d^3 / (6 (sum d^2)^1.5)``, ``d`` the jackknife values' mean minus each value (0 when
    they are all equal)."""
    reps = replicates[np.isfinite(replicates)]
    b = len(reps)
    if not b:
        raise ValueError("BCa needs finite replicates")
    tie = np.isclose(reps, point, rtol=0.0, atol=1e-12)
    below = (np.sum((reps < point) & ~tie) + 0.5 * np.sum(tie)) / b
    z0 = float(ndtri(min(max(below, 0.5 / b), 1.0 - 0.5 / b)))
    jk = jackknife[np.isfinite(jackknife)]
    dev = jk.mean() - jk if len(jk) else np.zeros(0)
    ss = float(np.sum(dev**2))
    accel = float(np.sum(dev**3) / (6.0 * ss**1.5)) if ss > 1e-24 else 0.0
    z = ndtri(np.array([(1 - level) / 2, (1 + level) / 2]))
    num = z0 + z
    lo, hi = np.clip(ndtr(z0 + num / np.maximum(1.0 - accel * num, 1e-12)), 0.0, 1.0)
    return float(lo), float(hi), z0, accel


def difference_interval(
    a: Sequence[FloatArray] | FloatArray,
    b: Sequence[FloatArray] | FloatArray,
    point: float,
    level: float = 0.95,
    jackknife: tuple[Sequence[FloatArray] | FloatArray, Sequence[FloatArray] | FloatArray]
    | None = None,
    method: str | None = None,
) -> dict[str, Any]:
    """``point`` (the difference a - b on the full test set) with the ``level`` interval of the
    paired scene-bootstrap replicate differences.

    ``a`` / ``b``: (B,) replicates, or lists of them (one per training seed, same
    multiplicities): the seed-mean difference is resampled. ``jackknife``: the (S,)
    leave-one-scene-out values of a and b (or lists per seed, :func:`jackknife_values`).
    ``method``: ``"bca"`` (the default with ``jackknife``; bias-corrected and accelerated, the
    limits are replicate quantiles, so they stay inside the statistic's range),
    ``"percentile"`` (the default without; the replicate quantiles at (1 -/+ level) / 2) or
    ``"basic"`` (``2 point - q``, which can leave the range; only to compare with). The result
    records the method, the unit and the number of clusters (scenes) and replicates, the
    percentile limits, ``bias`` (mean replicate minus point) and, for BCa, ``z0``, the
    acceleration and the quantile levels read.
    """
    method = method or ("bca" if jackknife is not None else "percentile")
    if method not in INTERVAL_METHODS:
        raise ValueError(f"method must be one of {INTERVAL_METHODS}, got {method!r}")
    if method == "bca" and jackknife is None:
        raise ValueError("the BCa interval needs the jackknife values")
    diff = seed_mean(a) - seed_mean(b)
    diff = diff[np.isfinite(diff)]
    jd = None if jackknife is None else seed_mean(jackknife[0]) - seed_mean(jackknife[1])
    out: dict[str, Any] = {
        "diff": float(point),
        "low": math.nan,
        "high": math.nan,
        "method": {"bca": "BCa", "percentile": "percentile", "basic": "basic"}[method],
        "level": level,
        "unit": UNIT,
        "clusters": None if jd is None else len(jd),
        "replicates": len(diff),
    }
    if not len(diff) or not math.isfinite(point):
        return out
    q_lo, q_hi = (float(x) for x in np.quantile(diff, [(1 - level) / 2, (1 + level) / 2]))
    out |= {"percentile_low": q_lo, "percentile_high": q_hi, "bias": float(np.mean(diff) - point)}
    if method == "percentile":
        out |= {"low": q_lo, "high": q_hi}
    elif method == "basic":
        out |= {"low": 2 * point - q_hi, "high": 2 * point - q_lo}
    else:
        assert jd is not None
        lo, hi, z0, accel = bca_levels(diff, point, jd, level)
        b_lo, b_hi = (float(x) for x in np.quantile(diff, [lo, hi]))
        out |= {
            "low": b_lo,
            "high": b_hi,
            "z0": z0,
            "acceleration": accel,
            "levels": [lo, hi],
        }
    return out
