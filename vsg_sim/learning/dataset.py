"""Training data: scene-level splits and one labelled graph per ordered scan pair.

Splits come from each scene's 3RScan ``type`` (whole scenes, so no pair leaks between splits);
a graph is the SOURCE scan's scene graph (:func:`vsg_sim.learning.embedding.scan_graph`)
labelled against the target scan with :func:`vsg_sim.data.labels.pair_labels`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from torch_geometric.data import Data

from vsg_sim.data.labels import LabelConfig, pair_labels, scene_pairs
from vsg_sim.data.scene import Dataset, Scan, Scene
from vsg_sim.learning.embedding import EmbeddingSpec, scan_graph, with_labels

#: True change probabilities per (reference id, rescan id): (instance ids (N,), probs (N, 3)).
TruthMapping = Mapping[tuple[str, str], tuple[np.ndarray, np.ndarray]]


class TrainingError(ValueError):
    """A training configuration or data set cannot be used."""


@dataclass(frozen=True)
class Splits:
    """Scene-level splits. ``held_out_from_train`` says the validation scenes were carved out of
    the training split because the data set has none."""

    train: tuple[Scene, ...]
    validation: tuple[Scene, ...]
    test: tuple[Scene, ...]
    held_out_from_train: bool = False

    def to_text(self) -> str:
        """``scene_id<TAB>split`` lines (the split file written beside a checkpoint)."""
        rows = [
            (s.scene_id, name)
            for name in ("train", "validation", "test")
            for s in getattr(self, name)
        ]
        return "".join(f"{sid}\t{name}\n" for sid, name in sorted(rows))


def make_splits(dataset: Dataset, validation_fraction: float = 0.15, seed: int = 0) -> Splits:
    """Splits from each scene's 3RScan ``type``; without validation scenes, a seeded share of
    the training scenes becomes validation (whole scenes, so no pair leaks between splits)."""
    train, val, test = (dataset.split("train"), dataset.split("validation"), dataset.split("test"))
    if not train:
        raise TrainingError("the data set has no training scenes (3RScan type 'train')")
    if val:
        return Splits(train, val, test)
    if len(train) < 2:
        raise TrainingError(
            "the data set has no validation scenes and only one training scene to carve them from"
        )
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(train))
    k = max(1, round(validation_fraction * len(train)))
    held = set(order[:k].tolist())
    return Splits(
        tuple(s for i, s in enumerate(train) if i not in held),
        tuple(s for i, s in enumerate(train) if i in held),
        test,
        held_out_from_train=True,
    )


def split_scans(scenes: Sequence[Scene]) -> list[Scan]:
    """Every scan (reference and rescans) of ``scenes``."""
    return [scan for scene in scenes for scan in scene.scans]


@dataclass(frozen=True)
class PairKey:
    scene_id: str
    source_id: str
    target_id: str


def scene_graphs(
    scenes: Sequence[Scene],
    spec: EmbeddingSpec,
    label_config: LabelConfig | None = None,
    truth: TruthMapping | None = None,
    reference_source_only: bool = False,
) -> tuple[list[Data], list[PairKey]]:
    """One labelled graph per ordered scan pair of ``scenes`` (source scan as input).

    A scan's graph is built once and shared by all pairs it is the source of. Where ``truth``
    holds the pair (synthetic reference -> rescan), the graph gets ``p_true`` (N, 3) aligned to
    its node order.

    Args:
        reference_source_only: keep only pairs whose source is the reference scan (the pairs
            the Bayes oracle is defined on).
    """
    label_config = label_config or LabelConfig()
    graphs: list[Data] = []
    keys: list[PairKey] = []
    for scene in scenes:
        cache: dict[str, Data] = {}
        for source, target in scene_pairs(scene):
            if reference_source_only and source != scene.scene_id:
                continue
            if source not in cache:
                to_ref = (
                    scene.to_reference(source) if spec.config.edge_frame == "reference" else None
                )
                cache[source] = scan_graph(scene.scan(source), spec, to_reference=to_ref)
            lab = pair_labels(scene, source, target, label_config)
            p_true = None
            if truth is not None and (source, target) in truth:
                ids, probs = truth[(source, target)]
                p_true = align_truth(lab.instance_ids, np.asarray(ids), np.asarray(probs), source)
            graphs.append(with_labels(cache[source], lab.y, lab.mask, p_true))
            keys.append(PairKey(scene.scene_id, source, target))
    return graphs, keys


def align_truth(
    node_ids: np.ndarray, truth_ids: np.ndarray, probs: np.ndarray, where: str
) -> np.ndarray:
    """Reorder (K, 3) true probabilities given for ``truth_ids`` to the graph's ``node_ids``."""
    index = {int(i): k for k, i in enumerate(truth_ids)}
    missing = [int(i) for i in node_ids if int(i) not in index]
    if missing:
        raise TrainingError(
            f"scan {where}: the ground truth has no probabilities for objects {missing[:5]}"
        )
    return probs[[index[int(i)] for i in node_ids]]


# ---------------------------------------------------------------------------------------------
