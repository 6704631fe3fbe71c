"""The public real 3RScan / 3DSSG metadata as labelled scene graphs, with no geometry.

Two public files are read from one folder (``DIR``):

* ``3RScan.json`` (the 3RScan project page, https://waldjohannau.github.io/RIO/): every
  reference scan with its rescans and, per full-form rescan, the objects listed as rigidly
  moved (``rigid``) and as removed (``removed``), relative to the reference;
* the 3DSSG "subset" file of the validation split (https://3dssg.github.io/), read with
  :func:`vsg_sim.data.read_3dssg_subset`: sub-graphs (``split`` numbers) of each scan with
  their objects (id -> label, 160 classes) and relationships (27 predicates). It covers the 47
  validation references (and 110 of their rescans, which are not needed). It is found as
  ``DIR/3DSSG_subset_relationships_validation.json``, ``DIR/3DSSG_subset/relationships_validation.json``
  or ``DIR/relationships_validation.json``.

Per covered reference the sub-graphs are merged into one scene graph (the union of their
objects and of their relationship triples; an object with two labels is an error). No box is
public, so the objects get placeholder boxes (unit cubes, centres on a line 1 m apart); they
never reach a model: the embedding (:data:`REAL_EMBEDDING`) has node geometry off and tau 0 m,
so an edge is a related pair only, and :func:`relation_graph` zeroes the three geometry values
of the edge vector. The subset file carries no attributes or states, so the node vector is the
class one-hot alone.

Labels (:func:`pair_labels` with ``position_rule="annotated"``, reference -> rescan pairs
only): **position** = listed in the rescan's ``rigid`` list (defined where the object survives),
**instance** = listed in its ``removed`` list. An object of the lists that the subset graph
lacks is not labelled (counted in :attr:`RealData.counts`). **State** changes are not in
``3RScan.json`` (and the subset has no states): that column is never defined. Only
non-structural objects are labelled (:func:`inspectable_mask`, the env's rule: not floor or
ceiling, not a structural class of the taxonomy); structural objects stay in the graph as
nodes (walls and floors carry ``attached to`` / ``standing on`` relations). Short-form rescans
(the test split) have no ``removed`` list; they are skipped and counted.

**A 3RScan-format folder instead** (``DIR/3RScan.json`` and ``DIR/3DSSG/objects.json``, no
subset file: a synthetic set of ``python -m vsg_sim.data generate``, or the full release): its
validation references are read with :func:`vsg_sim.data.load_dataset` and reduced to exactly
what the public files hold (classes and relations; boxes, attributes and states dropped), so
the same protocol measures what it can detect at this size on data whose within-class context
is known (the generator's), or absent (``generate --context-strength 0``).
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch_geometric.data import Data

from vsg_sim.data.formats import (
    OBJECTS_FILE,
    RELATIONSHIPS_FILE,
    DatasetError,
    DatasetWarning,
)
from vsg_sim.data.labels import INSTANCE, POSITION, LabelConfig, pair_labels
from vsg_sim.data.rescans import read_scenes_index
from vsg_sim.data.scene import ObjectSet, Relationships, Scan, Scene
from vsg_sim.data.subset import SubsetGraph, read_3dssg_subset
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.learning.embedding import (
    EDGE_GEOMETRY_DIM,
    EmbeddingConfig,
    EmbeddingSpec,
    scan_graph,
    with_labels,
)

SCENES_FILE = "3RScan.json"
#: Where the 3DSSG subset's validation file may lie under ``DIR`` (the first found is read).
SUBSET_FILES: tuple[str, ...] = (
    "3DSSG_subset_relationships_validation.json",
    "3DSSG_subset/relationships_validation.json",
    "relationships_validation.json",
)
#: Labels of the real track: 3RScan's rigid lists (no boxes to compare centroids with).
REAL_LABELS = LabelConfig(position_rule="annotated")
#: The embedding of the real track: class one-hot nodes, related pairs as the only edges, an
#: object hears the predicates of both directions (the shipped model's setting, fixed before
#: the real data was read; not tuned on it).
REAL_EMBEDDING = EmbeddingConfig(
    tau_m=0.0,
    tau_percentile=None,
    use_attributes=False,
    node_geometry=False,
    edge_relations="both",
)
#: Classes that are never inspected by name, whatever the taxonomy says (the env's rule).
NOT_INSPECTED = ("floor", "ceiling")


@dataclass(frozen=True)
class RealData:
    """The labelled real metadata: one scene per covered reference.

    Attributes:
        scenes: per reference (3RScan.json order), the merged subset graph as the reference
            scan and one rescan per full-form rescan (the reference's objects less the removed
            ones; no relationships); rescans are never a model input.
        taxonomy: what the class ids refer to.
        files: file name -> sha256 of the files read (a resumed run must read the same).
        source: which layout was read (module docstring).
        counts: aggregate counts (module docstring; :func:`real_counts`).
    """

    scenes: tuple[Scene, ...]
    taxonomy: Taxonomy
    files: dict[str, str]
    source: str = "public 3RScan.json and 3DSSG subset (validation)"
    counts: dict[str, Any] = field(default_factory=dict)

    @property
    def reference_ids(self) -> list[str]:
        return [s.scene_id for s in self.scenes]


def find_real_files(root: Path | str) -> tuple[Path, Path]:
    """``(3RScan.json, the subset file or 3DSSG/objects.json)`` under ``root`` (module
    docstring); a missing one is a :class:`DatasetError` naming it and where to download it."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder (--real-root needs the folder of the files)")
    scenes = root / SCENES_FILE
    if not scenes.is_file():
        raise DatasetError(
            f"{scenes}: file not found (3RScan.json is on the 3RScan project page, "
            "https://waldjohannau.github.io/RIO/)"
        )
    for name in (*SUBSET_FILES, OBJECTS_FILE):
        if (root / name).is_file():
            return scenes, root / name
    raise DatasetError(
        f"{root / SUBSET_FILES[0]}: file not found (nor {', '.join(SUBSET_FILES[1:])}, nor a "
        f"3RScan-format {OBJECTS_FILE}); the 3DSSG subset is on the 3DSSG project page, "
        "https://3dssg.github.io/"
    )


def merge_subset(
    graphs: Sequence[SubsetGraph], path: Path
) -> dict[str, tuple[NDArray[np.int64], NDArray[np.int64], Relationships]]:
    """Scan id -> (sorted instance ids, class ids, unique triples) of all its sub-graphs."""
    objects: dict[str, dict[int, int]] = {}
    triples: dict[str, set[tuple[int, int, int]]] = {}
    for g in graphs:
        objs = objects.setdefault(g.scan_id, {})
        for i, c in zip(g.instance_ids.tolist(), g.class_ids.tolist(), strict=True):
            if objs.setdefault(i, c) != c:
                raise DatasetError(
                    f"{path}: scan {g.scan_id}, object {i}: two different labels in its "
                    f"sub-graphs (split {g.split} and an earlier one)"
                )
        rel = g.relationships
        triples.setdefault(g.scan_id, set()).update(
            zip(rel.subjects.tolist(), rel.objects.tolist(), rel.predicates.tolist(), strict=True)
        )
    out = {}
    for scan_id, objs in objects.items():
        ids = np.array(sorted(objs), dtype=np.int64)
        cls = np.array([objs[i] for i in ids.tolist()], dtype=np.int64)
        t = np.array(sorted(triples[scan_id]), dtype=np.int64).reshape(-1, 3)
        out[scan_id] = (ids, cls, Relationships(t[:, 0].copy(), t[:, 1].copy(), t[:, 2].copy()))
    return out


def placeholder_objects(
    ids: NDArray[np.int64], class_ids: NDArray[np.int64], taxonomy: Taxonomy
) -> ObjectSet:
    """Objects without geometry: unit boxes 1 m apart on the x axis (module docstring)."""
    n = len(ids)
    centroids = np.zeros((n, 3))
    centroids[:, 0] = np.arange(n, dtype=np.float64)
    return ObjectSet(
        instance_ids=ids,
        class_ids=class_ids,
        labels=tuple(taxonomy.classes[int(c)].label for c in class_ids),
        attributes=np.zeros((n, taxonomy.num_attributes), dtype=bool),
        states=tuple(frozenset() for _ in range(n)),
        centroids=centroids,
        extents=np.ones((n, 3)),
        rotations=np.tile(np.eye(3), (n, 1, 1)),
    )


def inspectable_mask(objects: ObjectSet, taxonomy: Taxonomy) -> NDArray[np.bool_]:
    """(N,) bool: the non-structural objects (not floor or ceiling, not a structural class),
    the objects the env's robot inspects (``envs.episodes``) and the track labels."""
    return np.array(
        [
            lab not in NOT_INSPECTED and not taxonomy.classes[int(c)].structural
            for lab, c in zip(objects.labels, objects.class_ids, strict=True)
        ],
        dtype=bool,
    )


def _scene(entry: dict[str, Any], graph: tuple[Any, ...], taxonomy: Taxonomy) -> Scene | None:
    """The scene of one 3RScan.json entry whose reference the subset covers (``None``: it has
    no full-form rescan)."""
    ids, cls, rels = graph
    ref_objects = placeholder_objects(ids, cls, taxonomy)
    rescans, annotations = [], []
    for ann in entry["rescans"]:
        if ann.form != "full":
            continue
        keep = np.flatnonzero(~np.isin(ids, ann.removed_ids))
        rescans.append(Scan(ann.scan_id, ref_objects.take(keep), Relationships.empty()))
        annotations.append(ann)
    if not rescans:
        return None
    reference = Scan(entry["reference"], ref_objects, rels)
    return Scene(entry["reference"], entry["type"], reference, tuple(rescans), tuple(annotations))


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _subset_scenes(
    scenes_path: Path, subset_path: Path, taxonomy: Taxonomy
) -> tuple[list[Scene], int]:
    """The covered references of the public files, and the short-form rescans skipped."""
    with warnings.catch_warnings():
        # a rigid object listed twice with two motions: the motions are not used here
        warnings.simplefilter("ignore", DatasetWarning)
        index = read_scenes_index(scenes_path)
    graphs = merge_subset(read_3dssg_subset(subset_path, taxonomy), subset_path)
    scenes, skipped_short = [], 0
    for entry in index:
        if entry["reference"] not in graphs:
            continue
        skipped_short += sum(a.form != "full" for a in entry["rescans"])
        scene = _scene(entry, graphs[entry["reference"]], taxonomy)
        if scene is not None:
            scenes.append(scene)
    if not scenes:
        raise DatasetError(
            f"{subset_path}: covers no reference scan of {scenes_path} that has a full-form "
            "rescan (moved / removed lists); is it the validation subset?"
        )
    return scenes, skipped_short


def _dataset_scenes(root: Path, taxonomy: Taxonomy) -> tuple[list[Scene], int]:
    """The validation references of a 3RScan-format folder, reduced to classes and relations."""
    from vsg_sim.data.reader import load_dataset

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DatasetWarning)
        dataset = load_dataset(root, taxonomy, splits=("validation",))
    scenes, skipped_short = [], 0
    for scene in dataset.split("validation"):
        o = scene.reference.objects
        entry = {"reference": scene.scene_id, "type": scene.split, "rescans": scene.annotations}
        skipped_short += sum(a.form != "full" for a in scene.annotations)
        reduced = _scene(
            entry, (o.instance_ids, o.class_ids, scene.reference.relationships), taxonomy
        )
        if reduced is not None:
            scenes.append(reduced)
    if not scenes:
        raise DatasetError(
            f"{root / SCENES_FILE}: no validation reference with a full-form rescan (moved / "
            "removed lists)"
        )
    return scenes, skipped_short


def load_real_data(root: Path | str, taxonomy: Taxonomy | None = None) -> RealData:
    """Read and label the public real metadata under ``root``, or the validation references
    of a 3RScan-format folder (module docstring).

    Raises:
        DatasetError: a file is missing or malformed (one line naming it), or no reference
            with a full-form rescan is covered.
    """
    taxonomy = taxonomy or default_taxonomy()
    scenes_path, graphs_path = find_real_files(root)
    if graphs_path.name == Path(OBJECTS_FILE).name:
        scenes, skipped = _dataset_scenes(Path(root), taxonomy)
        source = "3RScan-format folder (its validation references, classes and relations only)"
        read = [scenes_path, graphs_path, Path(root) / RELATIONSHIPS_FILE]
    else:
        scenes, skipped = _subset_scenes(scenes_path, graphs_path, taxonomy)
        source = "public 3RScan.json and 3DSSG subset (validation)"
        read = [scenes_path, graphs_path]
    data = RealData(tuple(scenes), taxonomy, {p.name: _digest(p) for p in read}, source)
    counts = real_counts(data)
    counts["short_form_rescans_skipped"] = skipped
    return RealData(data.scenes, taxonomy, data.files, source, counts)


def real_labels(
    scene: Scene, rescan_id: str, taxonomy: Taxonomy
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(N, 3) labels and masks of the reference -> ``rescan_id`` pair, masked to the
    non-structural objects (module docstring)."""
    lab = pair_labels(scene, scene.scene_id, rescan_id, REAL_LABELS)
    mask = lab.mask & inspectable_mask(scene.reference.objects, taxonomy)[:, None]
    return lab.y & mask, mask


def real_counts(data: RealData) -> dict[str, Any]:
    """References, pairs, objects and labelled entries / positives per variability, and the
    listed objects that the subset graphs lack."""
    objects = entries_pos = entries_inst = moved = removed = 0
    unlabelled = {"moved": 0, "removed": 0}
    for scene in data.scenes:
        ref = scene.reference.objects
        objects += int(inspectable_mask(ref, data.taxonomy).sum())
        for rescan, ann in zip(scene.rescans, scene.annotations, strict=True):
            y, mask = real_labels(scene, rescan.scan_id, data.taxonomy)
            entries_pos += int(mask[:, POSITION].sum())
            entries_inst += int(mask[:, INSTANCE].sum())
            moved += int(y[:, POSITION].sum())
            removed += int(y[:, INSTANCE].sum())
            unlabelled["moved"] += int((~np.isin(ann.rigid_ids, ref.instance_ids)).sum())
            unlabelled["removed"] += int((~np.isin(ann.removed_ids, ref.instance_ids)).sum())
    return {
        "references": len(data.scenes),
        "pairs": sum(len(s.rescans) for s in data.scenes),
        "objects": objects,
        "position": {"entries": entries_pos, "positives": moved},
        "instance": {"entries": entries_inst, "positives": removed},
        "listed_but_not_in_subset": unlabelled,
    }


@dataclass(frozen=True)
class RealRows:
    """Every (reference object, reference -> rescan pair) row, in graph order.

    Attributes:
        y, mask: (M, 3) labels and where they are defined (non-structural objects only).
        classes: (M,) full-taxonomy class id of the row's object.
        scene: (M,) index of the row's reference in :attr:`RealData.scenes`.
    """

    y: NDArray[np.bool_]
    mask: NDArray[np.bool_]
    classes: NDArray[np.int64]
    scene: NDArray[np.int64]


def row_table(data: RealData) -> RealRows:
    """The rows of :func:`labelled_graphs` over all scenes (scene, rescan, node order)."""
    ys, masks, classes, scenes = [], [], [], []
    for i, scene in enumerate(data.scenes):
        cls = scene.reference.objects.class_ids
        for rescan in scene.rescans:
            y, mask = real_labels(scene, rescan.scan_id, data.taxonomy)
            ys.append(y)
            masks.append(mask)
            classes.append(cls)
            scenes.append(np.full(len(cls), i, dtype=np.int64))
    return RealRows(
        np.concatenate(ys), np.concatenate(masks), np.concatenate(classes), np.concatenate(scenes)
    )


def relation_graph(scan: Scan, spec: EmbeddingSpec) -> Data:
    """:func:`~vsg_sim.learning.embedding.scan_graph` of a placeholder-box scan with the
    geometry values of the edge vector (and ``geom``) set to 0: only classes and relations."""
    g = scan_graph(scan, spec)
    g.edge_attr = g.edge_attr.clone()
    g.edge_attr[:, -EDGE_GEOMETRY_DIM:] = 0.0
    g.geom = torch.zeros_like(g.geom)
    return g


def labelled_graphs(scenes: Sequence[Scene], spec: EmbeddingSpec, taxonomy: Taxonomy) -> list[Data]:
    """One labelled graph per reference -> rescan pair of ``scenes`` (their order; each
    reference's graph built once and shared)."""
    out = []
    for scene in scenes:
        graph = relation_graph(scene.reference, spec)
        for rescan in scene.rescans:
            y, mask = real_labels(scene, rescan.scan_id, taxonomy)
            out.append(with_labels(graph, y, mask))
    return out
