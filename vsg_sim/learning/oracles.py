"""Reference predictors of a synthetic data set: the bounds and floors the models are read against.

* **Bayes oracle**: the generator's true probabilities (they include each scene's latent
  activity, which no scene graph shows).
* **Activity-blind oracle** (:func:`vsg_sim.synth.activity_blind_probabilities`): the same
  generator with the activity set to its mean, the per-class scales solved again: the best a
  model that sees the reference graph can do, to first order.
* **Ideal class prior**: every object gets the exact mean true probability of its class over
  all reference -> rescan pairs of the data set (state among objects with a state that survive,
  position among survivors, instance over all): a class prior fitted on infinite data.

All are given per scene as ``scene id -> (sorted reference instance ids (N,), (N, 3)
probabilities)`` (:data:`ScenePredictions`) and aligned to graphs with
:func:`scores_on_graphs`. They read the ground truth; they are never inputs of a model.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from torch_geometric.data import Data

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import PairKey, TrainingError, align_truth
from vsg_sim.synth import GeneratorTruth

ScenePredictions = Mapping[str, tuple[np.ndarray, np.ndarray]]


def truth_scenes(truth: GeneratorTruth) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The true probabilities per scene (the same for every rescan of a reference)."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for p in truth:
        out.setdefault(p.reference_id, (p.instance_ids, p.probabilities))
    return out


def ideal_class_rates(dataset: Dataset, truth: GeneratorTruth) -> dict[int, np.ndarray]:
    """Class id -> (3,) exact class rates: the mean true probability over all reference ->
    rescan pairs, state weighted by P(survives) among objects with a state, position by
    P(survives), instance unweighted (the conditioning of the label masks)."""
    sums: dict[int, np.ndarray] = {}
    weights: dict[int, np.ndarray] = {}
    for p in truth:
        objects = dataset.scene(p.reference_id).reference.objects
        if not np.array_equal(objects.instance_ids, p.instance_ids):
            raise TrainingError(
                f"scene {p.reference_id}: the ground truth's objects differ from the data set's"
            )
        survive = 1.0 - p.probabilities[:, 2]
        w = np.stack([survive * p.has_state, survive, np.ones(len(survive))], axis=1)
        for k, c in enumerate(objects.class_ids.tolist()):
            sums[c] = sums.get(c, np.zeros(3)) + w[k] * p.probabilities[k]
            weights[c] = weights.get(c, np.zeros(3)) + w[k]
    return {c: sums[c] / np.maximum(weights[c], 1e-12) for c in sums}


def ideal_prior_scenes(
    dataset: Dataset, truth: GeneratorTruth
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The ideal class prior as :data:`ScenePredictions` (state 0 for objects without a state)."""
    rates = ideal_class_rates(dataset, truth)
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for scene_id, (ids, probs) in truth_scenes(truth).items():
        objects = dataset.scene(scene_id).reference.objects
        p = np.stack([rates[int(c)] for c in objects.class_ids]).reshape(-1, 3)
        p[:, 0] = np.where(probs[:, 0] > 0, p[:, 0], 0.0)
        out[scene_id] = (ids, p)
    return out


def blind_oracle_scenes(
    root: Path | str, taxonomy: Taxonomy, without: Iterable[str] = ()
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The activity-blind oracle of the synthetic set at ``root`` (its generator config is
    replayed, a few seconds), optionally with context factors switched off."""
    from vsg_sim.synth import activity_blind_probabilities, read_config

    return activity_blind_probabilities(read_config(root), taxonomy, without=without)


def scores_on_graphs(
    graphs: Sequence[Data], keys: Sequence[PairKey], scenes: ScenePredictions
) -> np.ndarray:
    """(M, 3) per-scene probabilities stacked in the row order of the graphs (reference ->
    rescan graphs only: their nodes are the reference objects)."""
    if len(graphs) != len(keys):
        raise TrainingError(f"{len(keys)} keys for {len(graphs)} graphs")
    out = []
    for g, key in zip(graphs, keys, strict=True):
        if key.source_id != key.scene_id:
            raise TrainingError(
                f"pair {key.source_id} -> {key.target_id}: the source is not the reference"
            )
        if key.scene_id not in scenes:
            raise TrainingError(f"scene {key.scene_id}: no reference probabilities")
        ids, probs = scenes[key.scene_id]
        out.append(
            align_truth(g.instance_ids.numpy(), np.asarray(ids), np.asarray(probs), key.scene_id)
        )
    return np.concatenate(out).reshape(-1, 3) if out else np.zeros((0, 3))
