"""Training on many futures: more labels of the training reference -> rescan pairs.

A realised rescan is one random outcome of the change process, so a label is one coin flip of
the object's true probability. :func:`vsg_sim.synth.sample_outcomes` draws further outcomes of
the same pairs from the same process; :func:`attach_sampled_outcomes` adds them to the training graphs
(the reference graph is the input of every future, so the grouped training loop still runs the
model once per source graph: the cost grows only with the label rows, not with K).

Weighting (:attr:`vsg_sim.learning.training.TrainConfig.future_weight`): ``"pair"`` gives each
of the K futures of a pair the weight 1/K (on its mask and its ``pair_weight``): the loss sees
the pair's average label, which tends to the true probabilities as K grows, and a batch still
holds ``batch_size`` pairs; ``"future"`` counts every future as a pair of its own, so the
reference pairs outweigh the pairs with a rescan as source K to 1.

Only synthetic data has futures; validation and test keep their one realised outcome.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from torch_geometric.data import Data

from vsg_sim.learning.dataset import PairKey, TrainingError
from vsg_sim.learning.embedding import with_labels
from vsg_sim.synth.sampled_outcomes import SampledOutcomes


def load_sampled_outcomes(
    root: Path | str, count: int, seed: int, scenes: Sequence[str] | None = None
) -> SampledOutcomes:
    """``count`` further futures of every reference -> rescan pair of the synthetic set at
    ``root`` (its generator config is replayed; a few seconds). ``scenes``: only these."""
    from vsg_sim.synth import SynthError, read_config, sample_outcomes

    try:
        config = read_config(root)
    except SynthError as exc:
        raise TrainingError(f"futures need a synthetic data set: {exc}") from None
    return sample_outcomes(config, count, seed, scenes=scenes)


def attach_sampled_outcomes(
    graphs: Sequence[Data],
    keys: Sequence[PairKey],
    futures: SampledOutcomes,
    count: int,
    weighting: str = "pair",
) -> tuple[list[Data], list[PairKey]]:
    """The graphs with ``count - 1`` futures added after every reference -> rescan graph.

    Args:
        graphs, keys: labelled training graphs and their pairs (:func:`scene_graphs`).
        futures: at least ``count - 1`` futures of every reference -> rescan pair in ``keys``.
        count: labels per reference pair (the realised one and ``count - 1`` futures).
        weighting: ``"pair"`` or ``"future"`` (module docstring).

    Returns:
        graphs and keys; a future shares its pair's key (same source graph, same group).
    """
    if count < 1:
        raise TrainingError(f"futures count must be >= 1, got {count}")
    if count - 1 > futures.count:
        raise TrainingError(f"{count} futures asked, {futures.count + 1} available")
    if weighting not in ("pair", "future"):
        raise TrainingError(f"unknown future weighting {weighting!r}; known: pair, future")
    w = 1.0 / count if weighting == "pair" else 1.0
    out_g: list[Data] = []
    out_k: list[PairKey] = []
    for g, key in zip(graphs, keys, strict=True):
        if key.source_id != key.scene_id or count == 1:
            out_g.append(g)
            out_k.append(key)
            continue
        if (key.scene_id, key.target_id) not in futures.pairs:
            raise TrainingError(
                f"pair {key.scene_id} -> {key.target_id}: no futures (not the data set's "
                "generator config?)"
            )
        pf = futures.pair(key.scene_id, key.target_id)
        if not np.array_equal(pf.instance_ids, g.instance_ids.numpy()):
            raise TrainingError(
                f"pair {key.scene_id} -> {key.target_id}: the futures' objects differ from the "
                "scan's (not the data set's generator config?)"
            )
        y, mask = pf.labels()
        out_g.append(with_labels(g, g.y.numpy(), g.mask.numpy() * w, pair_weight=w))
        out_k.append(key)
        for k in range(count - 1):
            out_g.append(with_labels(g, y[k], mask[k] * w, pair_weight=w))
            out_k.append(key)
    return out_g, out_k
