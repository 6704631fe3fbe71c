"""Training for perception error: DeltaVSG trained and validated on PERCEIVED reference graphs.

With :attr:`TrainConfig.perception <vsg_sim.learning.training_config.TrainConfig.perception>`
set to a level other than ``"none"``, :func:`vsg_sim.learning.training.train` feeds the model
what a robot's perception pipeline would give it (:mod:`vsg_sim.data.perception`) and keeps
the targets true:

* **input**: the reference scan of every training scene is perceived (objects missed by size,
  similar classes confused, boxes noised, relations missed and invented); the graph of a
  reference -> rescan pair is the PERCEIVED reference's. Rescans stay true, so a pair with a
  rescan as source (``pairs="all"``) keeps its true graph.
* **targets**: the labels of the TRUE reference -> rescan pair (and of the K - 1 sampled
  futures, outcomes of the true generator, :mod:`vsg_sim.learning.sampled_outcomes`) restricted
  to the detected objects, matched by instance id. A missed object is not trained on; a
  relabelled one keeps its true labels under its perceived class.
* **augmentation**: every epoch draws a FRESH perceived copy of the training references (copy
  ``e`` for epoch ``e``: each scene's generator is seeded by ``perception_seed``, ``e`` and the
  scene id, :func:`copy_seed`), so the model never sees one fixed noise draw twice and a run
  (and its resume) is deterministic given the seeds. The positive weights and the class rates
  of DeltaVSG's prior come from copy 1 (the first epoch's).
* **validation** (early stopping, Platt calibration, thresholds): ONE fixed perceived copy
  (copy 0) of the validation references at the same level, with the same futures: the
  deployment condition, a robot's own map. The embedding (class encoding, tau) is fitted on
  the true training scans, as without perception.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor
from torch_geometric.data import Data

from vsg_sim.data.labels import pair_labels
from vsg_sim.data.perception import ConfusionTable, perceive_scene, read_confusions
from vsg_sim.data.scene import Scene
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import PairKey, TrainingError, scene_graphs
from vsg_sim.learning.embedding import EmbeddingSpec, scan_graph, with_labels
from vsg_sim.learning.graph_groups import Group, group_graphs
from vsg_sim.learning.training_config import TrainConfig
from vsg_sim.synth.sampled_outcomes import SampledOutcomes

#: What a run with perception trains and validates on (its log line and card).
PERCEIVED = (
    "training on a fresh perceived copy of the training references every epoch (true labels "
    "of the detected objects); validation on one fixed perceived copy of the validation "
    "references at the same level"
)
#: The perceived copy of the validation references (training epochs use copies 1, 2, ...).
VALIDATION_COPY = 0


def copy_seed(seed: int, copy: int, scene_id: str) -> np.random.SeedSequence:
    """The seed of one scene's perceived copy ``copy`` (0: validation, e: epoch e)."""
    return np.random.SeedSequence([seed, copy, zlib.crc32(scene_id.encode("utf-8"))])


@dataclass(frozen=True)
class ReferenceLabels:
    """The TRUE labels of every kept pair of one scene's reference, stacked.

    Attributes:
        scene: the true scene.
        keys: (T,) the pair of every stacked outcome (a future repeats its pair's key).
        y: (T, N, 3) labels of the N true reference objects (0/1 floats).
        mask: (T, N, 3) defined-label masks, times the outcome's weight.
        pairs: the number of scan pairs the T outcomes stand for.
    """

    scene: Scene
    keys: tuple[PairKey, ...]
    y: Tensor
    mask: Tensor
    pairs: float


def reference_labels(
    scene: Scene,
    targets: Sequence[str],
    config: TrainConfig,
    futures: SampledOutcomes | None,
    weighting: str,
) -> ReferenceLabels:
    """The realised labels of reference -> ``targets`` and their ``config.futures - 1``
    futures, in the order of :func:`~vsg_sim.learning.sampled_outcomes.attach_sampled_outcomes`
    (a pair, then its futures); ``weighting`` ``"pair"`` gives each outcome 1/K."""
    k = config.futures
    w = 1.0 / k if weighting == "pair" and k > 1 else 1.0
    ref = scene.scene_id
    ids = scene.reference.objects.instance_ids
    ys: list[np.ndarray] = []
    masks: list[np.ndarray] = []
    keys: list[PairKey] = []
    for target in targets:
        lab = pair_labels(scene, ref, target, config.labels)
        ys.append(lab.y[None])
        masks.append(lab.mask[None] * w)
        if k > 1:
            if futures is None or (ref, target) not in futures.pairs:
                raise TrainingError(f"pair {ref} -> {target}: no futures")
            pf = futures.pair(ref, target)
            if not np.array_equal(pf.instance_ids, ids):
                raise TrainingError(f"pair {ref} -> {target}: the futures' objects differ")
            fy, fm = pf.labels()
            ys.append(fy[: k - 1])
            masks.append(fm[: k - 1] * w)
        keys += [PairKey(ref, ref, target)] * k
    y = torch.as_tensor(np.concatenate(ys).astype(np.float32))
    mask = torch.as_tensor(np.concatenate(masks).astype(np.float32))
    return ReferenceLabels(scene, tuple(keys), y, mask, float(len(targets)) * w * k)


def _reference_graph(seen: Scene, spec: EmbeddingSpec) -> Data:
    """The (unlabelled) graph of ``seen``'s reference scan, as :func:`scene_graphs` builds it."""
    frame = seen.to_reference(seen.scene_id) if spec.config.edge_frame == "reference" else None
    return scan_graph(seen.reference, spec, to_reference=frame)


def _detected_rows(true: Scene, seen: Scene) -> np.ndarray:
    """(M,) rows of the true reference's objects that the perceived reference kept."""
    true_ids = true.reference.objects.instance_ids
    seen_ids = seen.reference.objects.instance_ids
    rows = np.searchsorted(true_ids, seen_ids)
    if np.any(rows >= len(true_ids)) or not np.array_equal(true_ids[rows], seen_ids):
        raise TrainingError("a perceived reference holds objects the true one does not")
    return rows


def perceived_group(labels: ReferenceLabels, seen: Scene, spec: EmbeddingSpec) -> Group:
    """One training :class:`Group`: the perceived reference's graph with the true labels of
    its M detected objects ((T * M, 3) stacked)."""
    graph = _reference_graph(seen, spec)
    rows = torch.as_tensor(_detected_rows(labels.scene, seen))
    t, m = labels.y.shape[0], len(rows)
    y = labels.y[:, rows].reshape(t * m, 3)
    mask = labels.mask[:, rows].reshape(t * m, 3)
    return Group(
        graph=with_labels(graph, y[:m].numpy(), mask[:m].numpy()),
        members=tuple(range(t)),
        y=y,
        mask=mask,
        rows=torch.arange(m).repeat(t),
        positives=float((y * mask).sum()),
        pairs=labels.pairs,
    )


def label_view(group: Group) -> Data:
    """A graph-like view of ``group``'s stacked labels with the class of every row: what the
    positive weights and the class rates (``fit_statistics``) read of training graphs."""
    return Data(cls=group.graph.cls[group.rows], y=group.y, mask=group.mask)


@dataclass(frozen=True)
class _ScenePlan:
    """One training scene: its reference pairs' true labels (None: no reference pair kept)
    and the fixed groups of its pairs with a rescan as source."""

    labels: ReferenceLabels | None
    fixed: tuple[Group, ...]


@dataclass(frozen=True)
class PerceivedData:
    """What :func:`vsg_sim.learning.training.train` trains on with perception (the fields of
    its unperceived counterpart, plus the groups of every epoch).

    Attributes:
        train_graphs: label views (:func:`label_view`) of epoch 1's groups: the positive
            weights and class rates are read from them.
        train_keys: one key per view.
        val_graphs, val_keys: the perceived validation graphs (copy 0), one per outcome.
        num_train_pairs: training scan pairs (before futures).
        epoch_groups: epoch (1, 2, ...) -> that epoch's training groups (a fresh copy).
    """

    spec: EmbeddingSpec
    train_graphs: list[Data]
    train_keys: list[PairKey]
    val_graphs: list[Data]
    val_keys: list[PairKey]
    num_train_pairs: int
    epoch_groups: Callable[[int], list[Group]]


def _kept_pairs(
    scenes: Sequence[Scene], config: TrainConfig, max_train_pairs: int | None
) -> list[PairKey]:
    """The training pairs in :func:`scene_graphs` order, with the same seeded subset of
    ``max_train_pairs`` as the unperceived run."""
    keys = [
        PairKey(s.scene_id, a, b)
        for s in scenes
        for a in s.scan_ids
        for b in s.scan_ids
        if a != b and (config.pairs != "reference" or a == s.scene_id)
    ]
    if max_train_pairs is not None and max_train_pairs < len(keys):
        keep = np.sort(
            np.random.default_rng(config.seed).choice(
                len(keys), size=max(max_train_pairs, 1), replace=False
            )
        )
        keys = [keys[i] for i in keep]
    return keys


def _scene_plans(
    scenes: Sequence[Scene],
    spec: EmbeddingSpec,
    config: TrainConfig,
    futures: SampledOutcomes | None,
    keys: Sequence[PairKey],
) -> list[_ScenePlan]:
    """Per training scene: the true labels of its kept reference pairs, and the groups of its
    kept rescan-source pairs (true graphs, built once)."""
    kept = set(keys)
    plans = []
    for scene in scenes:
        ref = scene.scene_id
        targets = [k.target_id for k in keys if k.scene_id == ref and k.source_id == ref]
        labels = (
            reference_labels(scene, targets, config, futures, config.future_weight)
            if targets
            else None
        )
        fixed: tuple[Group, ...] = ()
        if config.pairs != "reference":
            graphs, gkeys = scene_graphs([scene], spec, config.labels)
            pick = [i for i, k in enumerate(gkeys) if k.source_id != ref and k in kept]
            sources = [gkeys[i].source_id for i in pick]
            ids = [sorted(set(sources)).index(src) for src in sources]
            if pick:
                fixed = tuple(group_graphs([graphs[i] for i in pick], ids))
        plans.append(_ScenePlan(labels, fixed))
    return plans


def _validation_graphs(
    scenes: Sequence[Scene],
    spec: EmbeddingSpec,
    config: TrainConfig,
    futures: SampledOutcomes | None,
    perceive: Callable[[Scene, int], Scene],
) -> tuple[list[Data], list[PairKey]]:
    """Every validation pair, one graph per outcome: the reference pairs (and their futures,
    each counted) on perceived copy 0 with the true labels of the detected objects, the
    rescan-source pairs on their true graphs."""
    graphs: list[Data] = []
    keys: list[PairKey] = []
    for scene in scenes:
        ref = scene.scene_id
        labels = reference_labels(scene, scene.scan_ids[1:], config, futures, "future")
        seen = perceive(scene, VALIDATION_COPY)
        base = _reference_graph(seen, spec)
        rows = torch.as_tensor(_detected_rows(scene, seen))
        for t, key in enumerate(labels.keys):
            graphs.append(
                with_labels(base, labels.y[t, rows].numpy(), labels.mask[t, rows].numpy())
            )
            keys.append(key)
        rest, rest_keys = scene_graphs([scene], spec, config.labels)
        for g, k in zip(rest, rest_keys, strict=True):
            if k.source_id != ref:
                graphs.append(g)
                keys.append(k)
    return graphs, keys


def perceived_training_data(
    train_scenes: Sequence[Scene],
    val_scenes: Sequence[Scene],
    spec: EmbeddingSpec,
    taxonomy: Taxonomy,
    config: TrainConfig,
    max_train_pairs: int | None = None,
    futures: SampledOutcomes | None = None,
) -> PerceivedData:
    """The training and validation data of a run with ``config.perception`` (module
    docstring): ``spec`` is the embedding fitted on the true training scans."""
    if config.futures > 1 and futures is None:
        raise TrainingError(f"TrainConfig.futures={config.futures} needs the generator's futures")
    table: ConfusionTable = read_confusions(taxonomy=taxonomy)

    def perceive(scene: Scene, copy: int) -> Scene:
        rng = np.random.default_rng(copy_seed(config.perception_seed, copy, scene.scene_id))
        return perceive_scene(scene, config.perception, rng, taxonomy, table)

    keys = _kept_pairs(train_scenes, config, max_train_pairs)
    plans = _scene_plans(train_scenes, spec, config, futures, keys)

    def epoch_groups(epoch: int) -> list[Group]:
        out: list[Group] = []
        for plan in plans:
            if plan.labels is not None:
                seen = perceive(plan.labels.scene, epoch)
                out.append(perceived_group(plan.labels, seen, spec))
            out.extend(plan.fixed)
        return out

    views = [label_view(g) for g in epoch_groups(1)]
    view_keys = [PairKey(f"group{i}", "", "") for i in range(len(views))]
    val_graphs, val_keys = _validation_graphs(val_scenes, spec, config, futures, perceive)
    return PerceivedData(spec, views, view_keys, val_graphs, val_keys, len(keys), epoch_groups)
