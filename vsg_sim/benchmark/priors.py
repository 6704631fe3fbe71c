"""What the planners may learn from the TRAINING split before a run (never from the trials).

* :func:`class_change_rates`: per-class change frequencies (the ``class_prior`` planner);
* :func:`training_activity_prior`: how far the true outcomes of training pairs lie from the
  model's predictions, as weights over a grid of logit offsets (the ``adaptive_activity``
  planner's prior of a scene's activity, :func:`vsg_sim.planners.adaptive.fit_activity_prior`).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.benchmark.protocol import Protocol, counted_changes, counted_probabilities
from vsg_sim.data.labels import LabelConfig, pair_labels
from vsg_sim.data.scene import Dataset
from vsg_sim.data.statistics import class_change_counts, smoothed_class_rates
from vsg_sim.data.taxonomy import Taxonomy


def class_change_rates(
    dataset: Dataset, num_classes: int, labels: LabelConfig, smoothing: float = 2.0
) -> np.ndarray:
    """(C, 3) per-class change rates on the TRAINING split's reference -> rescan pairs.

    :func:`vsg_sim.data.statistics.smoothed_class_rates` (the formula) of the counts over every
    reference object against each rescan of the training scenes; classes never seen get the
    overall rate.
    """

    def entries() -> Iterator[tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.bool_]]]:
        for scene in dataset.split("train"):
            cls = scene.reference.objects.class_ids
            for rescan in scene.rescans:
                lab = pair_labels(scene, scene.scene_id, rescan.scan_id, labels)
                yield cls, lab.y, lab.mask

    k, n = class_change_counts(entries(), num_classes)
    return smoothed_class_rates(k, n, smoothing)


def inspectable_rows(objects: Any, taxonomy: Taxonomy) -> NDArray[np.int64]:
    """Rows of the objects a robot inspects (the env's rule: not structural, not floor or
    ceiling)."""
    return np.array(
        [
            i
            for i, (lab, cid) in enumerate(zip(objects.labels, objects.class_ids, strict=True))
            if lab not in ("floor", "ceiling") and not taxonomy.classes[int(cid)].structural
        ],
        dtype=np.int64,
    )


def training_activity_prior(
    dataset: Dataset,
    predictor: Any,
    protocol: Protocol,
    taxonomy: Taxonomy,
    labels: LabelConfig | None = None,
) -> NDArray[np.float64]:
    """(K,) weights of :data:`vsg_sim.planners.adaptive.DEFAULT_ACTIVITY_GRID`, fitted by EM on the
    training split's reference -> rescan pairs: the model's change probabilities of the
    inspectable objects (kinds that count) against their labels."""
    import torch

    from vsg_sim.planners import combine_change_probabilities
    from vsg_sim.planners.adaptive import fit_activity_prior

    labels = labels or LabelConfig()
    predicted, outcomes = [], []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # hundreds of tiny graphs: threads only contend
    try:
        for scene in dataset.split("train"):
            ref = scene.reference
            rows = inspectable_rows(ref.objects, taxonomy)
            if rows.size == 0:
                continue
            probs = counted_probabilities(predictor.predict(ref).probabilities, protocol)
            p = combine_change_probabilities(probs, ref.objects.has_state())[rows]
            for rescan in scene.rescans:
                lab = pair_labels(scene, scene.scene_id, rescan.scan_id, labels)
                predicted.append(p)
                outcomes.append(counted_changes(lab.y, lab.mask, protocol)[rows])
    finally:
        torch.set_num_threads(threads)
    if not predicted:
        raise ValueError("the data set has no training pairs to fit the activity prior on")
    return fit_activity_prior(predicted, outcomes)


def training_sight_detection(
    dataset: Dataset,
    protocol: Protocol,
    env_kwargs: dict[str, Any],
    labels: LabelConfig | None = None,
) -> dict[str, Any]:
    """The share of true changes (kinds that count) the noiseless sensor reports from the
    object's viewpoint, per line-of-sight bin of the prior map, over the TRAINING split's
    reference -> rescan pairs (:func:`vsg_sim.planners.sighted.fit_sight_detection`; the
    forecast of the ``*_sighted`` planners; about 3 s for the default set: viewpoints and
    readings only, no driving). ``env_kwargs``: the run's env options, so the sensor is the
    run's."""
    from vsg_sim.envs.change_detection import EpisodeError, VSGChangeDetectionEnv
    from vsg_sim.planners.sighted import fit_sight_detection

    labels = labels or LabelConfig()
    pairs = [(s, r.scan_id) for s in dataset.split("train") for r in s.rescans]
    if not pairs:
        raise ValueError("the data set has no training pairs to fit the sight detection on")
    env = VSGChangeDetectionEnv(dataset, split="train", cache_size=0, **env_kwargs)
    los, changed, reported = [], [], []
    try:
        for i, (scene, realised) in enumerate(pairs):
            lab = pair_labels(scene, scene.scene_id, realised, labels)
            counted_all = counted_changes(lab.y, lab.mask, protocol)  # per prior object
            if not counted_all.any():
                continue  # nothing to learn from (and the env has no episode on it)
            try:
                env.reset(
                    seed=i,
                    options={"scene_id": scene.scene_id, "pair": (scene.scene_id, realised),
                             "n": None},
                )  # fmt: skip
            except EpisodeError:  # no room for the base in this scan
                continue
            prior = scene.scan(scene.scene_id).objects
            counted = counted_all[np.searchsorted(prior.instance_ids, env.object_ids)]
            los.append(env.line_of_sight())
            changed.append(counted)
            reported.append(counted & env.detectable_changes())
    finally:
        env.close()
    if not los:
        raise ValueError("no training pair with a change that counts: cannot fit sight detection")
    out = fit_sight_detection(los, changed, reported)
    out["pairs"] = len(los)
    return out
