"""An episode's variability predictions, looked up from a :class:`VariabilitySource`.

A source maps a prior scan to (instance ids, (K, 3) change probabilities). The env asks it
once per scan (the answer is checked, sorted by id and cached) and picks the rows of the
episode's inspectable objects; whatever is wrong (a scan the source lacks, a bad shape or
value, objects without a prediction) is an :class:`~vsg_sim.envs.config.EpisodeError` that
names the scan.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vsg_sim.data.scene import Scene
from vsg_sim.envs.config import EpisodeError
from vsg_sim.envs.observation import VariabilitySource

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: One scan's predictions: (K,) instance ids ascending, (K, 3) their probabilities.
ScanPredictions = tuple[IntArray, FloatArray]


def predicted_probabilities(
    source: VariabilitySource | None,
    cache: dict[str, ScanPredictions],
    scene: Scene,
    key: str,
    object_ids: IntArray,
) -> FloatArray | None:
    """(N, 3) predictions for prior scan ``key``'s objects ``object_ids`` (None without a
    source); the source is asked once per scan, its answer kept in ``cache``."""
    if source is None:
        return None
    if key not in cache:
        cache[key] = _scan_predictions(source, scene, key)
    ids, probs = cache[key]
    return _rows_of(key, ids, probs, object_ids)


def _scan_predictions(source: VariabilitySource, scene: Scene, key: str) -> ScanPredictions:
    """What ``source`` predicts for scan ``key``, checked and sorted by instance id."""
    try:
        raw_ids, raw_probs = source(scene.scan(key))
    except KeyError as exc:  # a table without this scan
        raise EpisodeError(f"scan {key}: {exc.args[0] if exc.args else exc}") from None
    ids: IntArray = np.asarray(raw_ids, dtype=np.int64)
    probs: FloatArray = np.asarray(raw_probs, dtype=np.float64)
    if probs.shape != (len(ids), 3) or not np.isfinite(probs).all():
        raise EpisodeError(
            f"scan {key}: the variability source returned probabilities of shape "
            f"{probs.shape} (finite values, ({len(ids)}, 3) expected)"
        )
    if (probs < 0).any() or (probs > 1).any():
        raise EpisodeError(f"scan {key}: predicted probabilities outside [0, 1]")
    order = np.argsort(ids)
    return ids[order], probs[order]


def _rows_of(key: str, ids: IntArray, probs: FloatArray, object_ids: IntArray) -> FloatArray:
    """The rows of ``probs`` (sorted ``ids``) of ``object_ids``; every one must be there."""
    pos = np.searchsorted(ids, object_ids)
    pos = np.minimum(pos, len(ids) - 1) if len(ids) else pos
    if len(ids) == 0 or not np.array_equal(ids[pos], object_ids):
        missing = sorted(set(object_ids.tolist()) - set(ids.tolist()))
        raise EpisodeError(
            f"scan {key}: the variability source has no prediction for objects {missing[:5]}"
        )
    out: FloatArray = probs[pos]
    return out


__all__ = ["ScanPredictions", "predicted_probabilities"]
