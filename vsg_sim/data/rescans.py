"""``3RScan.json``: the scenes, their splits and the rescans' change annotations.

Both rescan forms are read: the full form (``transform``, ``rigid`` as a list of dicts with
per-object transforms, ``nonrigid``, ``removed``) and the short test form (``rigid`` as a plain
list of ids, nothing else). Every transform must be a rigid motion
(:func:`~vsg_sim.data.scene.first_non_rigid`); every scan id a plain folder name. An object
listed twice counts once (real 3RScan repeats 30 entries); a rigid object listed twice with
different motions keeps the first and raises a :class:`~vsg_sim.data.formats.DatasetWarning`.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.formats import (
    DatasetError,
    DatasetWarning,
    as_int,
    as_scan_id,
    parse_matrix,
    parse_rigid_transform,
    read_json,
    require,
    show,
)
from vsg_sim.data.scene import RIGID_TOLERANCE, SPLITS, RescanAnnotation, Split, first_non_rigid


def parse_rescan(entry: Any, where: str) -> RescanAnnotation:
    """One entry of a scene's ``scans`` list; ``where`` names the file and the scene."""
    scan_id = as_scan_id(require(entry, "reference", where), where)
    where = f"{where}, rescan {scan_id}"
    rigid = entry.get("rigid", [])
    if not isinstance(rigid, list):
        raise DatasetError(f"{where}: 'rigid' must be a list")
    full = "transform" in entry or any(isinstance(r, dict) for r in rigid)
    if not full:
        ids = np.unique(np.array([as_int(r, f"{where}: rigid") for r in rigid], dtype=np.int64))
        z = np.zeros(0, dtype=np.int64)
        return RescanAnnotation(scan_id, "short", None, ids, None, z, z.copy())
    transform = parse_rigid_transform(require(entry, "transform", where), where)
    motions: dict[int, np.ndarray] = {}
    for k, r in enumerate(rigid):
        w = f"{where}: rigid[{k}]"
        iid = as_int(require(r, "instance_reference", w), w)
        w = f"{where}: rigid object {iid}"
        if "instance_rescan" in r and as_int(r["instance_rescan"], w) != iid:
            raise DatasetError(
                f"{w}: instance_rescan {show(r['instance_rescan'])} differs from "
                "instance_reference (3RScan keeps an object's id across scans)"
            )
        motion = parse_matrix(require(r, "transform", w), w)
        if iid not in motions:
            motions[iid] = motion
        elif not np.allclose(motion, motions[iid], atol=RIGID_TOLERANCE):
            # Real 3RScan lists 29 objects twice, one of them with two different motions.
            warnings.warn(
                f"{w}: listed twice with different transforms; the first is used",
                DatasetWarning,
                stacklevel=2,
            )
    ids = np.array(sorted(motions), dtype=np.int64)
    mats = np.array([motions[i] for i in ids.tolist()], dtype=np.float64).reshape(len(ids), 4, 4)
    if (found := first_non_rigid(mats)) is not None:  # one vectorised check for all of them
        row, problem = found
        raise DatasetError(f"{where}: rigid object {int(ids[row])}: transform {problem}")

    def id_list(key: str) -> np.ndarray:
        vals = entry.get(key, [])
        if not isinstance(vals, list):
            raise DatasetError(f"{where}: '{key}' must be a list")
        # np.unique sorts and drops repeats (real 3RScan lists one nonrigid object twice)
        return np.unique(np.array([as_int(v, f"{where}: {key}") for v in vals], dtype=np.int64))

    return RescanAnnotation(
        scan_id, "full", transform, ids, mats, id_list("nonrigid"), id_list("removed")
    )


def parse_scene_header(entry: Any, index: int, path: Path) -> tuple[str, Split, str]:
    """``(reference id, split, where)`` of the ``index``-th scene of ``3RScan.json``."""
    where = f"{path}: scene[{index}]"
    ref_id = as_scan_id(require(entry, "reference", where), where)
    where = f"{path}: scene {ref_id}"
    split = require(entry, "type", where)
    if not isinstance(split, str) or split not in SPLITS:
        raise DatasetError(f"{where}: 'type' is {show(split)}, expected one of {SPLITS}")
    return ref_id, split, where


def parse_rescans(entry: Any, where: str) -> tuple[RescanAnnotation, ...]:
    """The ``scans`` list of one scene entry."""
    rescan_entries = require(entry, "scans", where)
    if not isinstance(rescan_entries, list):
        raise DatasetError(f"{where}: 'scans' must be a list")
    return tuple(parse_rescan(r, where) for r in rescan_entries)


def parse_ambiguity(groups: Any, where: str) -> tuple[tuple[tuple[int, int], ...], ...]:
    """3RScan ambiguity groups as tuples of (source, target) instance ids."""
    if not isinstance(groups, list):
        raise DatasetError(f"{where}: 'ambiguity' must be a list")
    out = []
    for g in groups:
        if not isinstance(g, list):
            raise DatasetError(f"{where}: each ambiguity group must be a list")
        w = f"{where}: ambiguity"
        out.append(
            tuple(
                (
                    as_int(require(e, "instance_source", w), w),
                    as_int(require(e, "instance_target", w), w),
                )
                for e in g
            )
        )
    return tuple(out)


def read_scenes_document(path: Path, root: str | None = None) -> list[Any]:
    """The raw list of scene entries of ``3RScan.json`` (``root``: see
    :func:`~vsg_sim.data.formats.read_json`)."""
    doc = read_json(path, root=root)
    if not isinstance(doc, list):
        raise DatasetError(f"{path}: expected a list of scenes")
    return doc


def read_scenes_index(path: Path | str) -> list[dict[str, Any]]:
    """Read only ``3RScan.json`` (scenes, splits, rescans): enough for statistics of real data.

    Returns a list of ``{"reference", "type", "rescans": [RescanAnnotation, ...]}``.
    """
    path = Path(path)
    out = []
    seen: set[str] = set()
    for i, entry in enumerate(read_scenes_document(path)):
        ref, split, where = parse_scene_header(entry, i, path)
        rescans = parse_rescans(entry, where)
        for sid in (ref, *(a.scan_id for a in rescans)):
            if sid in seen:
                raise DatasetError(f"{where}: scan {sid} appears more than once in the data set")
            seen.add(sid)
        out.append({"reference": ref, "type": split, "rescans": list(rescans)})
    return out
