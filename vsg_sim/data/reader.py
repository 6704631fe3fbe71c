"""Reader of the 3RScan / 3DSSG folder layout (:mod:`vsg_sim.data.formats`).

``3RScan.json`` (scenes, splits, rescan annotations) is parsed by :mod:`vsg_sim.data.rescans`;
this module reads the objects, boxes and relationships of every scan and assembles the
:class:`~vsg_sim.data.scene.Dataset`. Every problem is reported as
:class:`~vsg_sim.data.formats.DatasetError` naming the file, scan and object; nothing else
escapes (see the README's "Reliability" section for the list of checks).
"""

from __future__ import annotations

import os
from collections.abc import Collection, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from vsg_sim.data.formats import (
    IGNORED_ATTRIBUTE_CATEGORIES,
    OBJECTS_FILE,
    RELATIONSHIPS_FILE,
    SCENES_FILE,
    SEMSEG_FILE,
    DatasetError,
    as_int,
    as_str,
    as_vector,
    per_scan,
    read_json,
    require,
    show,
)
from vsg_sim.data.rescans import (
    parse_ambiguity,
    parse_rescans,
    parse_scene_header,
    read_scenes_document,
    read_scenes_index,
)
from vsg_sim.data.scene import (
    MAX_INSTANCE_ID,
    SPLITS,
    Dataset,
    ObjectSet,
    Relationships,
    Scan,
    Scene,
)
from vsg_sim.data.taxonomy import Taxonomy, TaxonomyError, default_taxonomy

__all__ = ["load_dataset", "parse_relationships", "read_scenes_index"]

#: One box per object: (centroid[3], axesLengths[3], normalizedAxes[9]).
Box = tuple[list[float], list[float], list[float]]
#: Data-model field names as ``semseg.v2.json`` calls them, for error messages.
_SEMSEG_FIELDS = {
    "'centroids'": "'obb.centroid'",
    "'extents'": "'obb.axesLengths'",
    "'rotations'": "'obb.normalizedAxes'",
}


def _semseg_path(root: Path, scan_id: str) -> Path:
    # os.path.exists is False on any OSError (an unreadable folder); the read then names it.
    direct = root / scan_id / SEMSEG_FILE
    if os.path.exists(direct):
        return direct
    nested = root / "scans" / scan_id / SEMSEG_FILE
    return nested if os.path.exists(nested) else direct


def _parse_boxes(path: Path, scan_id: str, base: str) -> dict[int, Box]:
    """semseg.v2.json -> {objectId: (centroid[3], axesLengths[3], normalizedAxes[9])}."""
    doc = read_json(path, root=base)
    groups = require(doc, "segGroups", str(path))
    # 3RScan names the scan in its own file: another scan's file (copied, or linked to from
    # two folders) would give this scan that scan's boxes
    if "scan_id" in doc and doc["scan_id"] != scan_id:
        raise DatasetError(
            f"{path}: holds the boxes of scan {show(doc['scan_id'])} ('scan_id'), not of "
            f"scan {scan_id}"
        )
    if not isinstance(groups, list):
        raise DatasetError(f"{path}: 'segGroups' must be a list")
    fast = _boxes_fast(groups)
    if fast is not None:
        return fast
    out: dict[int, Box] = {}
    for k, g in enumerate(groups):
        w = f"{path}: scan {scan_id}, segGroups[{k}]"
        oid = as_int(require(g, "objectId", w), w)
        w = f"{path}: scan {scan_id}, object {oid}"
        if oid in out:
            raise DatasetError(f"{w}: objectId {oid} appears twice (two boxes for one object)")
        obb = require(g, "obb", w)
        out[oid] = (
            as_vector(require(obb, "centroid", w), 3, f"{w}, obb.centroid"),
            as_vector(require(obb, "axesLengths", w), 3, f"{w}, obb.axesLengths"),
            as_vector(require(obb, "normalizedAxes", w), 9, f"{w}, obb.normalizedAxes"),
        )
    return out


def _boxes_fast(groups: list[Any]) -> dict[int, Box] | None:
    """Well-formed boxes in one pass; ``None`` sends the caller to the slow, precise path."""
    try:
        ids = [g["objectId"] for g in groups]
        obbs = [g["obb"] for g in groups]
        sizes = [
            (len(o["centroid"]), len(o["axesLengths"]), len(o["normalizedAxes"])) for o in obbs
        ]
        rows = [[*o["centroid"], *o["axesLengths"], *o["normalizedAxes"]] for o in obbs]
    except (TypeError, KeyError, IndexError, AttributeError):
        return None
    if any(s != (3, 3, 9) for s in sizes) or not {type(v) for r in rows for v in r} <= {int, float}:
        return None
    if not all(type(i) is int and 0 <= i <= MAX_INSTANCE_ID for i in ids):
        return None
    if len(set(ids)) != len(ids):
        return None
    try:
        arr = np.array(rows, dtype=np.float64).reshape(len(groups), 15)
    except OverflowError:
        return None
    if not np.isfinite(arr).all():
        return None
    lists = arr.tolist()
    return {i: (r[0:3], r[3:6], r[6:15]) for i, r in zip(ids, lists, strict=True)}


def _parse_objects(
    entries: Any,
    boxes: Mapping[int, Box],
    taxonomy: Taxonomy,
    scan_id: str,
    path: Path,
    semseg_path: Path,
) -> ObjectSet:
    if not isinstance(entries, list):
        raise DatasetError(f"{path}: scan {scan_id}: 'objects' must be a list")
    rows = []
    seen: set[int] = set()
    for k, o in enumerate(entries):
        w = f"{path}: scan {scan_id}, objects[{k}]"
        oid = as_int(require(o, "id", w), w)
        w = f"{path}: scan {scan_id}, object {oid}"
        if oid in seen:
            raise DatasetError(f"{w}: duplicate instance id")
        seen.add(oid)
        label = as_str(require(o, "label", w), w, "'label'")
        try:
            cid = taxonomy.class_id(label)
        except TaxonomyError as exc:
            raise DatasetError(f"{w}: {exc}") from None
        bits, states = _parse_attributes(o.get("attributes") or {}, taxonomy, w)
        if oid not in boxes:
            raise DatasetError(f"{w}: no oriented box for this object in {semseg_path}")
        rows.append((oid, cid, label, bits, states, boxes[oid]))
    rows.sort(key=lambda r: r[0])
    n = len(rows)
    attributes = np.zeros((n, taxonomy.num_attributes), dtype=bool)
    for i, r in enumerate(rows):
        attributes[i, r[3]] = True
    box = [r[5] for r in rows]
    return ObjectSet(
        instance_ids=np.array([r[0] for r in rows], dtype=np.int64),
        class_ids=np.array([r[1] for r in rows], dtype=np.int64),
        labels=tuple(r[2] for r in rows),
        attributes=attributes,
        states=tuple(r[4] for r in rows),
        centroids=np.array([b[0] for b in box], dtype=np.float64).reshape(n, 3),
        extents=np.array([b[1] for b in box], dtype=np.float64).reshape(n, 3),
        # normalizedAxes are the three axes as rows; rotation columns are the axes.
        rotations=np.array([b[2] for b in box], dtype=np.float64)
        .reshape(n, 3, 3)
        .transpose(0, 2, 1),
    )


def _parse_attributes(
    attrs: Any, taxonomy: Taxonomy, where: str
) -> tuple[list[int], frozenset[str]]:
    """3DSSG ``attributes`` (category -> list of values) -> attribute ids and the state set."""
    if not isinstance(attrs, dict):
        raise DatasetError(f"{where}: 'attributes' must be an object of category -> list")
    bits = []
    states: set[str] = set()
    for cat, values in attrs.items():
        if cat in IGNORED_ATTRIBUTE_CATEGORIES:
            continue
        if not isinstance(values, list):
            raise DatasetError(f"{where}: attributes[{cat!r}] must be a list")
        for v in values:
            if type(v) is not str:  # inline: this loop runs for every attribute value
                as_str(v, where, f"a value of attributes[{cat!r}]")
            try:
                bits.append(taxonomy.attribute_id(cat, v))
            except TaxonomyError as exc:
                raise DatasetError(f"{where}: {exc}") from None
            if cat == "state":
                states.add(v)
    return bits, frozenset(states)


def parse_relationships(
    entries: Any, taxonomy: Taxonomy, scan_id: str, path: Path, known: set[int]
) -> Relationships:
    """3DSSG ``[subject, object, rel_index, rel_name]`` entries of one scan.

    Subject and object must be objects of the scan (``known``), ``rel_index`` a line of the
    taxonomy's predicates and ``rel_name`` that line's text.
    """
    if entries is None:
        return Relationships.empty()
    if not isinstance(entries, list):
        raise DatasetError(f"{path}: scan {scan_id}: 'relationships' must be a list")
    fast = _relationships_fast(entries, taxonomy, known)
    if fast is not None:
        return fast
    # The slow path finds the first bad entry and names it.
    names = taxonomy.relationships
    subj, obj, pred = [], [], []
    for k, r in enumerate(entries):
        w = f"{path}: scan {scan_id}, relationships[{k}]"
        if not isinstance(r, list) or len(r) != 4:
            raise DatasetError(
                f"{w}: expected [subject, object, rel_index, rel_name], got {show(r)}"
            )
        s, o = as_int(r[0], w, "a subject id"), as_int(r[1], w, "an object id")
        p = as_int(r[2], w, "a rel_index", high=len(names) - 1)
        for role, i in (("subject", s), ("object", o)):
            if i not in known:
                raise DatasetError(f"{w}: {role} {i} is not an object of the scan")
        name = as_str(r[3], w, "rel_name")
        if name != names[p]:
            raise DatasetError(
                f"{path}: scan {scan_id}: relationship [{s}, {o}, {p}] is named {name!r}, "
                f"but rel_index {p} is {names[p]!r}"
            )
        subj.append(s)
        obj.append(o)
        pred.append(p)
    return Relationships(
        np.array(subj, dtype=np.int64),
        np.array(obj, dtype=np.int64),
        np.array(pred, dtype=np.int64),
    )


def _relationships_fast(
    entries: list[Any], taxonomy: Taxonomy, known: set[int]
) -> Relationships | None:
    """Vectorised parse of well-formed entries; ``None`` sends the caller to the slow path."""
    if not entries:
        return Relationships.empty()
    if not all(
        type(r) is list
        and len(r) == 4
        and type(r[0]) is int
        and type(r[1]) is int
        and type(r[2]) is int
        and type(r[3]) is str
        for r in entries
    ):
        return None
    try:
        arr = np.array([r[:3] for r in entries], dtype=np.int64)
    except OverflowError:
        return None
    names = taxonomy.relationships
    ids = np.fromiter(known, dtype=np.int64, count=len(known))
    if not np.isin(arr[:, :2], ids).all():
        return None
    if (arr[:, 2] < 0).any() or (arr[:, 2] >= len(names)).any():
        return None
    if any(r[3] != names[p] for r, p in zip(entries, arr[:, 2].tolist(), strict=True)):
        return None
    return Relationships(arr[:, 0].copy(), arr[:, 1].copy(), arr[:, 2].copy())


def load_dataset(
    root: Path | str,
    taxonomy: Taxonomy | None = None,
    *,
    progress: bool = False,
    splits: Collection[str] | None = None,
) -> Dataset:
    """Read a 3RScan-format data set root into a :class:`~vsg_sim.data.scene.Dataset`.

    The one loader of the project: ``validate``, ``stats``, ``labels``, the env's ``dataset=``,
    the benchmark's and the experiments' ``--data`` all read through it, so a malformed data
    set gets the same one-line error from each of them. Every scene of every split is read and
    checked (types, ids, rigid transforms, boxes, relationships, annotation lists, scans named
    once, every file a regular file inside ``root``), whatever ``splits`` keeps.

    Args:
        root: the folder holding ``3RScan.json`` and ``3DSSG/``.
        taxonomy: the classes, attributes and predicates to index by (default: the project's).
        progress: show a progress bar over scenes.
        splits: keep only the scenes of these splits (``None``: all); saves memory (the other
            splits are still read and checked, one scene at a time).

    Raises:
        DatasetError: naming the file, scan and object of the first problem found.
    """
    root = Path(root)
    try:
        return _load(root, taxonomy or default_taxonomy(), progress, splits)
    except (RecursionError, OverflowError, MemoryError) as exc:  # a last net: none is expected
        raise DatasetError(f"{root}: cannot read the data set ({type(exc).__name__})") from None


class _ScanReader:
    """Reads and checks the scans of one data set root (objects, boxes, relationships)."""

    def __init__(self, root: Path, base: str, taxonomy: Taxonomy) -> None:
        self.root = root
        self.base = base
        self.taxonomy = taxonomy
        self.objects_path = root / OBJECTS_FILE
        self.objects = per_scan(
            read_json(self.objects_path, root=self.base), "objects", self.objects_path
        )
        self.rel_path = root / RELATIONSHIPS_FILE
        self.relationships = (
            per_scan(read_json(self.rel_path, root=self.base), "relationships", self.rel_path)
            if os.path.lexists(self.rel_path)
            else {}
        )

    def read(self, scan_id: str) -> Scan:
        taxonomy, objects_path = self.taxonomy, self.objects_path
        if scan_id not in self.objects:
            raise DatasetError(f"{objects_path}: no entry for scan {scan_id}")
        seg = _semseg_path(self.root, scan_id)
        boxes = _parse_boxes(seg, scan_id, self.base)
        objs = _parse_objects(self.objects[scan_id], boxes, taxonomy, scan_id, objects_path, seg)
        if len(objs) == 0:
            raise DatasetError(f"{objects_path}: scan {scan_id} holds no objects")
        try:
            objs.validate(f"{seg}: scan {scan_id}", taxonomy.num_attributes)
        except ValueError as exc:
            message = str(exc)
            for field, name in _SEMSEG_FIELDS.items():
                message = message.replace(f"field {field}", name)
            raise DatasetError(message) from None
        rels = parse_relationships(
            self.relationships.get(scan_id),
            taxonomy,
            scan_id,
            self.rel_path,
            set(objs.instance_ids.tolist()),
        )
        return Scan(scan_id, objs, rels)

    def check_all_named(self, named: Collection[str], scenes_path: Path) -> None:
        """Every scan of ``objects.json`` / ``relationships.json`` is a scan of a scene (an
        entry no scene names is a truncated ``3RScan.json`` or another data set's file)."""
        for path, table in ((self.objects_path, self.objects), (self.rel_path, self.relationships)):
            extra = [s for s in table if s not in named]
            if extra:
                raise DatasetError(
                    f"{path}: scan {extra[0]} is a scan of no scene of {scenes_path} "
                    f"({len(extra)} such scans); is {scenes_path.name} complete?"
                )


def _load(
    root: Path,
    taxonomy: Taxonomy,
    progress: bool,
    splits: Collection[str] | None,
) -> Dataset:
    if splits is not None and (bad := sorted(set(splits) - set(SPLITS))):
        raise DatasetError(f"unknown splits {bad}; expected some of {SPLITS}")
    if not os.path.isdir(root):
        raise DatasetError(f"{root}: data set folder not found")
    scenes_path = root / SCENES_FILE
    base = os.path.realpath(root)  # every file read must resolve inside it
    scenes_doc = read_scenes_document(scenes_path, root=base)
    scans = _ScanReader(root, base, taxonomy)
    scenes = []
    seen: set[str] = set()
    bar: Iterable[Any] = tqdm(scenes_doc, desc="loading scenes", unit="scene", disable=not progress)
    for i, entry in enumerate(bar):
        ref_id, split, where = parse_scene_header(entry, i, scenes_path)
        annotations = parse_rescans(entry, where)
        for sid in (ref_id, *(a.scan_id for a in annotations)):
            if sid in seen:
                raise DatasetError(f"{where}: scan {sid} appears more than once in the data set")
            seen.add(sid)
        groups = entry.get("ambiguity")  # absent or null: none; {} or "" is refused
        ambiguity = parse_ambiguity([] if groups is None else groups, where)
        scene = Scene(
            scene_id=ref_id,
            split=split,
            reference=scans.read(ref_id),
            rescans=tuple(scans.read(a.scan_id) for a in annotations),
            annotations=annotations,
            ambiguity=ambiguity,
        )
        try:
            scene.validate_annotations()
        except ValueError as exc:
            raise DatasetError(f"{scenes_path}: {exc}") from None
        if splits is None or split in splits:  # every split is checked, only these are kept
            scenes.append(scene)
    scans.check_all_named(seen, scenes_path)
    return Dataset(tuple(scenes), taxonomy.digest())
