"""Intervals from paired scene-bootstrap replicates: percentile and BCa (and basic, to compare).

The learning side resamples whole SCENES (the independent unit) with the same multiplicities
for every model, so two models' replicates are paired; :func:`difference_interval` turns them
into the interval of the difference, :func:`bca_levels` gives the bias-corrected and
accelerated quantile levels (Efron 1987) from the replicates and the leave-one-scene-out
jackknife. How the replicates are made is :mod:`vsg_sim.learning.expected`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri

FloatArray = NDArray[np.float64]

__all__ = ["INTERVAL_METHODS", "UNIT", "bca_levels", "difference_interval", "seed_mean"]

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
