"""Issue 25 part 1, "one loader, one answer": the table of data sets every reader is run on.

Each :class:`DataCase` is a small edit of a copy of the hand-built ``tests/resources/tiny3rscan``
folder (two scenes: ``ref-a`` (train) with the full-form rescans ``scan-a1`` and ``scan-a2``,
``ref-t`` (test) with the short-form rescan ``scan-t1``). A malformed case gives the regular
expression its one error line must match; a valid case (``message=None``) must load everywhere.
``tests/data/test_one_loader.py`` runs every case through the library, ``validate``, ``stats``
and ``labels`` (and a subset through the env, the benchmark and the experiments);
``benchmarks/bench_bad_inputs.py`` imports the table.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

SCENES = "3RScan.json"
OBJECTS = "3DSSG/objects.json"
RELS = "3DSSG/relationships.json"
SEG_A1 = "scan-a1/semseg.v2.json"
SEG_REF = "ref-a/semseg.v2.json"

Edit = Callable[[Path], None]


@dataclass(frozen=True)
class DataCase:
    """One data set: ``edit`` changes a copy of the tiny folder in place; ``message`` is the
    regular expression of the error line (``None``: a valid data set, loaded by all)."""

    name: str
    category: str
    edit: Edit
    message: str | None
    #: whether the suite also runs it through the env and the benchmark (a representative subset)
    everywhere: bool = False


def copy_tiny(tiny: Path, dest: Path) -> Path:
    root = dest / "d"
    shutil.copytree(tiny, root, symlinks=True)
    return root


def on_json(file: str, fn: Callable[[Any], Any]) -> Edit:
    """An edit of one JSON file: ``fn(doc)`` edits in place (``None``) or returns raw text."""

    def edit(root: Path) -> None:
        path = root / file
        doc = json.loads(path.read_text(encoding="utf-8"))
        out = fn(doc)
        path.write_text(out if isinstance(out, str) else json.dumps(doc), encoding="utf-8")

    return edit


def on_bytes(file: str, fn: Callable[[bytes], bytes]) -> Edit:
    def edit(root: Path) -> None:
        path = root / file
        path.write_bytes(fn(path.read_bytes()))

    return edit


def set_item(get: Callable[[Any], Any], key: Any, value: Any) -> Callable[[Any], None]:
    def fn(doc: Any) -> None:
        get(doc)[key] = value

    return fn


def rescan(k: int = 0, scene: int = 0) -> Callable[[Any], Any]:
    return lambda d: d[scene]["scans"][k]


def rigid(k: int) -> Callable[[Any], Any]:
    return lambda d: d[0]["scans"][0]["rigid"][k]


def obj(k: int, scan: int = 0) -> Callable[[Any], Any]:
    return lambda d: d["scans"][scan]["objects"][k]


def rel(k: int, scan: int = 0) -> Callable[[Any], Any]:
    return lambda d: d["scans"][scan]["relationships"][k]


def group(oid: int) -> Callable[[Any], Any]:
    return lambda d: next(g for g in d["segGroups"] if g["objectId"] == oid)


def obb(oid: int) -> Callable[[Any], Any]:
    return lambda d: group(oid)(d)["obb"]


def column_major(m: np.ndarray) -> list[float]:
    return [float(v) for v in m.flatten(order="F")]


def matrix(change: Callable[[np.ndarray], None]) -> list[float]:
    m = np.eye(4)
    change(m)
    return column_major(m)


def scan_transform(values: Any) -> Edit:
    return on_json(SCENES, set_item(rescan(0), "transform", values))


def rigid_transform(k: int, values: Any) -> Edit:
    return on_json(SCENES, set_item(rigid(k), "transform", values))


def scaled(s: float) -> Callable[[np.ndarray], None]:
    def change(m: np.ndarray) -> None:
        m[:3, :3] *= s

    return change


def sheared(m: np.ndarray) -> None:
    m[0, 1] = 0.5


def rank_two(m: np.ndarray) -> None:
    m[:, 2] = 0


def mirrored(m: np.ndarray) -> None:
    m[0, 0] = -1


def last_row(m: np.ndarray) -> None:
    m[3] = [0.2, 0, 0, 1]


def noisy(m: np.ndarray) -> None:
    m[:3, :3] += 1e-5 * np.arange(9).reshape(3, 3) / 9  # within the 1e-3 tolerance


def replace_text(file: str, old: str, new: str) -> Edit:
    def edit(root: Path) -> None:
        path = root / file
        text = path.read_text(encoding="utf-8")
        assert old in text, (file, old)
        path.write_text(text.replace(old, new, 1), encoding="utf-8")

    return edit


def both(*edits: Edit) -> Edit:
    def edit(root: Path) -> None:
        for e in edits:
            e(root)

    return edit


# -- file-system edits ------------------------------------------------------------------------
def outside(root: Path) -> Path:
    """A folder beside the data set root (never read by a correct reader)."""
    out = root.parent / "outside"
    out.mkdir(exist_ok=True)
    return out


def link_out(relative: str) -> Edit:
    """Move ``relative`` (a file or a folder) out of the root and link to it from its place."""

    def edit(root: Path) -> None:
        target = outside(root) / Path(relative).name
        shutil.move(str(root / relative), target)
        os.symlink(target, root / relative)

    return edit


def link_inside(relative: str) -> Edit:
    """Move ``relative`` to ``store/`` inside the root and link to it (valid: stays inside)."""

    def edit(root: Path) -> None:
        (root / "store").mkdir(exist_ok=True)
        target = root / "store" / Path(relative).name
        shutil.move(str(root / relative), target)
        os.symlink(os.path.relpath(target, (root / relative).parent), root / relative)

    return edit


def self_loop(relative: str) -> Edit:
    def edit(root: Path) -> None:
        path = root / relative
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()
        os.symlink(path.name, path)

    return edit


def two_link_loop(relative: str) -> Edit:
    def edit(root: Path) -> None:
        path = root / relative
        path.unlink()
        other = path.with_name("loop.json")
        os.symlink(other.name, path)
        os.symlink(path.name, other)

    return edit


def dangling(relative: str) -> Edit:
    def edit(root: Path) -> None:
        (root / relative).unlink()
        os.symlink("does-not-exist.json", root / relative)

    return edit


def fifo(relative: str) -> Edit:
    def edit(root: Path) -> None:
        (root / relative).unlink()
        os.mkfifo(root / relative)

    return edit


def char_device(relative: str) -> Edit:
    """A character device (like /dev/null) in place of the file; a FIFO where mknod of a
    device is not allowed (not root), so the case still tests a special file."""

    def edit(root: Path) -> None:
        (root / relative).unlink()
        try:
            os.mknod(root / relative, stat.S_IFCHR | 0o600, os.makedev(1, 3))
        except (PermissionError, OSError):
            os.mkfifo(root / relative)

    return edit


def folder(relative: str) -> Edit:
    def edit(root: Path) -> None:
        (root / relative).unlink()
        (root / relative).mkdir()

    return edit


def remove(relative: str) -> Edit:
    def edit(root: Path) -> None:
        path = root / relative
        shutil.rmtree(path) if path.is_dir() else path.unlink()

    return edit


def sparse(relative: str, size: int = 300 * 2**20) -> Edit:
    def edit(root: Path) -> None:
        with open(root / relative, "r+b") as f:  # 300 MiB on paper, nothing on disk
            f.truncate(size)

    return edit


def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


def rename_scan(old: str, new: str) -> Edit:
    """Rename a scan everywhere: its folder and every file that names it."""

    def edit(root: Path) -> None:
        for name in (SCENES, OBJECTS, RELS, f"{old}/semseg.v2.json"):
            path = root / name
            text = path.read_text(encoding="utf-8")
            path.write_text(text.replace(f'"{old}"', json.dumps(new)), encoding="utf-8")
        os.rename(root / old, root / new)

    return edit


def nest_scans(root: Path) -> None:
    """Move every scan folder under ``scans/`` (the other layout of the release)."""
    (root / "scans").mkdir()
    for scan in ("ref-a", "scan-a1", "scan-a2", "ref-t", "scan-t1"):
        os.rename(root / scan, root / "scans" / scan)


def root_behind_link(root: Path) -> None:
    """The data set root itself a symbolic link to the real folder (valid)."""
    real = root.with_name("real-root")
    os.rename(root, real)
    os.symlink(real.name, root)


def add_validation_scene(root: Path) -> None:
    """A third scene, ``ref-v`` (validation), with no rescans: a copy of ``ref-t``."""
    shutil.copytree(root / "ref-t", root / "ref-v")
    seg = root / "ref-v" / "semseg.v2.json"
    seg.write_text(seg.read_text().replace('"ref-t"', '"ref-v"'))

    def scenes(d: Any) -> None:
        d.append({"reference": "ref-v", "type": "validation", "ambiguity": [], "scans": []})

    def objects(d: Any) -> None:
        entry = next(s for s in d["scans"] if s["scan"] == "ref-t")
        d["scans"].append({**json.loads(json.dumps(entry)), "scan": "ref-v"})

    on_json(SCENES, scenes)(root)
    on_json(OBJECTS, objects)(root)


def copy_semseg(source: str, dest: str) -> Edit:
    def edit(root: Path) -> None:
        shutil.copyfile(root / source / "semseg.v2.json", root / dest / "semseg.v2.json")

    return edit


def add_ghost_scan(file: str, key: str) -> Edit:
    """An entry of ``file`` for a scan that no scene of ``3RScan.json`` names."""

    def fn(d: Any) -> None:
        d["scans"].append({**json.loads(json.dumps(d["scans"][0])), "scan": "ghost"})
        assert key in d["scans"][-1]

    return on_json(file, fn)


def every_relationship_list_empty(d: Any) -> None:
    for entry in d["scans"]:
        entry["relationships"] = []


def ids_as_ints(d: Any) -> None:
    for scan in d["scans"]:
        for o in scan["objects"]:
            o["id"] = int(o["id"])


def ids_as_integral_floats(d: Any) -> None:
    for scan in d["scans"]:
        for o in scan["objects"]:
            o["id"] = float(o["id"])


def add_unknown_keys(d: Any) -> None:
    d[0]["comment"] = "unknown keys are ignored"
    d[0]["scans"][0]["note"] = {"deep": [1, 2, 3]}


def lexical_unicode(d: Any) -> None:
    d["scans"][0]["objects"][2]["attributes"]["lexical"] = ["Stühlchen", "椅子", "🪑"]


def max_id(d: Any) -> None:
    """Object 9 of ref-t renamed to the largest id allowed (2^31 - 1)."""
    d["scans"][3]["objects"][8]["id"] = str(2**31 - 1)


def max_id_box(d: Any) -> None:
    group(9)(d)["objectId"] = 2**31 - 1


def moved_and_removed(d: Any) -> None:
    """scan-a2's removed cup (6) also listed as moved: real 3RScan has 11 such, accepted."""
    d[0]["scans"][1]["rigid"].append(
        {"instance_reference": 6, "instance_rescan": 6, "symmetry": 0, "transform": matrix(noisy)}
    )


def rigid_twice_same_motion(d: Any) -> None:
    d[0]["scans"][0]["rigid"].append(json.loads(json.dumps(d[0]["scans"][0]["rigid"][0])))


def swap_relationship(d: Any) -> None:
    d["scans"][0]["relationships"].append([3, 4, 15, "standing on"])


def truncate(data: bytes) -> bytes:
    return data[: len(data) // 2]


def as_gzip(data: bytes) -> bytes:
    import gzip

    return gzip.compress(data, mtime=0)


def random_bytes(data: bytes) -> bytes:
    return np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes()


def latin1_label(data: bytes) -> bytes:
    return data.replace(b'"label": "chair"', b'"label": "chaise\xe9"', 1)


def utf16(data: bytes) -> bytes:
    return data.decode("utf-8").encode("utf-16")


def nul_bytes(data: bytes) -> bytes:
    return b"\x00" * 64


def empty(data: bytes) -> bytes:
    return b""


# ---------------------------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------------------------
_RESCAN = r"3RScan.json: scene ref-a, rescan scan-a1"
_OBJ_A = r"objects.json: scan ref-a"
_SEG1 = r"scan-a1/semseg.v2.json: scan scan-a1"

TRANSFORMS = [
    DataCase("scaled transform", "transforms", scan_transform(matrix(scaled(1.5))), _RESCAN + r": transform is not rigid: its rotation part is scaled", True),
    DataCase("sheared transform", "transforms", scan_transform(matrix(sheared)), _RESCAN + r": transform is not rigid"),
    DataCase("singular transform (all zeros)", "transforms", scan_transform(matrix(scaled(0.0))), _RESCAN + r": transform is not rigid.*singular", True),
    DataCase("rank-2 transform", "transforms", scan_transform(matrix(rank_two)), _RESCAN + r": transform is not rigid"),
    DataCase("mirrored transform", "transforms", scan_transform(matrix(mirrored)), _RESCAN + r": transform is a reflection"),
    DataCase("last row not 0 0 0 1", "transforms", scan_transform(matrix(last_row)), _RESCAN + r": transform is not rigid: its last row"),
    DataCase("NaN in a transform", "transforms", scan_transform([float("nan"), *matrix(lambda m: None)[1:]]), _RESCAN + r": transform holds a non-finite number", True),
    DataCase("Infinity in a transform", "transforms", scan_transform([*matrix(lambda m: None)[:12], float("inf"), 0, 0, 1]), _RESCAN + r": transform holds a non-finite number"),
    DataCase("1e400 in a transform", "transforms", replace_text(SCENES, "-1.0,\n     0.5,", "-1e400,\n     0.5,"), r"3RScan.json: scene ref-a, rescan scan-a2: transform holds a non-finite number"),
    DataCase("integer of 400 digits in a transform", "transforms", replace_text(SCENES, "-1.0,\n     0.5,", "1" + "0" * 400 + ",\n     0.5,"), r"rescan scan-a2: transform holds a number out of range"),
    DataCase("15 numbers for a transform", "transforms", scan_transform(matrix(lambda m: None)[:15]), _RESCAN + r": transform must be a list of 16 numbers, got 15"),
    DataCase("a 4x4 nested list for a transform", "transforms", scan_transform(np.eye(4).tolist()), _RESCAN + r": transform must be a list of 16 numbers, got 4"),
    DataCase("a string for a transform", "transforms", scan_transform("identity"), _RESCAN + r": transform must be a list of 16 numbers, got str"),
    DataCase("numbers as strings in a transform", "transforms", scan_transform([str(v) for v in matrix(lambda m: None)]), _RESCAN + r": transform holds a non-number"),
    DataCase("millimetre translation", "transforms", on_json(SCENES, lambda d: d[0]["scans"][0]["transform"].__setitem__(12, 2000.0)), _RESCAN + r": transform translates by 2000 m"),
    DataCase("full-form rescan without its transform", "transforms", on_json(SCENES, lambda d: d[0]["scans"][0].pop("transform")), _RESCAN + r": missing key 'transform'"),
    DataCase("scaled rigid-object motion", "transforms", rigid_transform(1, matrix(scaled(2.0))), _RESCAN + r": rigid object 4: transform is not rigid"),
    DataCase("singular rigid-object motion", "transforms", rigid_transform(0, matrix(scaled(0.0))), _RESCAN + r": rigid object 3: transform is not rigid"),
    DataCase("NaN in a rigid-object motion", "transforms", rigid_transform(0, [float("nan")] * 16), _RESCAN + r": rigid object 3: transform holds a non-finite number"),
    DataCase("9 numbers for a rigid-object motion", "transforms", rigid_transform(0, matrix(lambda m: None)[:9]), _RESCAN + r": rigid object 3: transform must be a list of 16 numbers, got 9"),
]  # fmt: skip

DUPLICATES = [
    DataCase("object listed twice in objects.json", "duplicate objects", on_json(OBJECTS, lambda d: d["scans"][0]["objects"].append(dict(obj(2)(d)))), _OBJ_A + r", object 3: duplicate instance id", True),
    DataCase("object listed as '3' and 3", "duplicate objects", on_json(OBJECTS, lambda d: d["scans"][0]["objects"].append({**obj(2)(d), "id": 3})), _OBJ_A + r", object 3: duplicate instance id"),
    DataCase("two boxes for one object", "duplicate objects", on_json(SEG_A1, lambda d: d["segGroups"].append(json.loads(json.dumps(group(3)(d))))), _SEG1 + r", object 3: objectId 3 appears twice"),
    DataCase("two overlapping boxes, one objectId", "duplicate objects", on_json(SEG_A1, lambda d: d["segGroups"].append({**json.loads(json.dumps(group(4)(d))), "id": 99, "obb": {**obb(4)(d), "centroid": [0.1, 0.1, 0.1]}})), _SEG1 + r", object 4: objectId 4 appears twice"),
    DataCase("scan listed twice in objects.json", "duplicate objects", on_json(OBJECTS, lambda d: d["scans"].append(json.loads(json.dumps(d["scans"][0])))), r"objects.json: scan ref-a appears twice"),
    DataCase("scan listed twice in relationships.json", "duplicate objects", on_json(RELS, lambda d: d["scans"].append(json.loads(json.dumps(d["scans"][0])))), r"relationships.json: scan ref-a appears twice"),
    DataCase("object without a box", "duplicate objects", on_json(SEG_A1, lambda d: d["segGroups"].remove(group(5)(d))), r"objects.json: scan scan-a1, object 5: no oriented box for this object"),
]  # fmt: skip

_ID = r"expected an integer id, got "
_RANGE = r"an integer id must be in 0\.\.2147483647"
IDS = [
    DataCase("negative object id", "ids", on_json(OBJECTS, set_item(obj(2), "id", "-3")), _OBJ_A + r", objects\[2\]: " + _RANGE, True),
    DataCase("fractional object id", "ids", on_json(OBJECTS, set_item(obj(2), "id", 3.5)), _OBJ_A + r", objects\[2\]: " + _ID + r"3\.5"),
    DataCase("fractional object id as a string", "ids", on_json(OBJECTS, set_item(obj(2), "id", "3.5")), _OBJ_A + r", objects\[2\]: " + _ID + r"'3\.5'"),
    DataCase("boolean object id", "ids", on_json(OBJECTS, set_item(obj(2), "id", True)), _OBJ_A + r", objects\[2\]: " + _ID + "True"),
    DataCase("object id 2^31", "ids", on_json(OBJECTS, set_item(obj(2), "id", 2**31)), _OBJ_A + r", objects\[2\]: " + _RANGE + ", got 2147483648", True),
    DataCase("object id 2^63 as a string", "ids", on_json(OBJECTS, set_item(obj(2), "id", str(2**63))), _OBJ_A + r", objects\[2\]: " + _RANGE),
    DataCase("object id of 5000 digits", "ids", replace_text(OBJECTS, '"id": "3"', '"id": ' + "9" * 5000), r"objects.json: malformed JSON \(Exceeds the limit \(4300 digits\)"),
    DataCase("object id not a number", "ids", on_json(OBJECTS, set_item(obj(2), "id", "chair")), _OBJ_A + r", objects\[2\]: " + _ID + "'chair'"),
    DataCase("object id null", "ids", on_json(OBJECTS, set_item(obj(2), "id", None)), _OBJ_A + r", objects\[2\]: " + _ID + "None"),
    DataCase("negative objectId", "ids", on_json(SEG_A1, set_item(group(3), "objectId", -3)), _SEG1 + r", segGroups\[2\]: " + _RANGE),
    DataCase("fractional objectId", "ids", on_json(SEG_A1, set_item(group(3), "objectId", 3.25)), _SEG1 + r", segGroups\[2\]: " + _ID + r"3\.25"),
    DataCase("objectId 2^40", "ids", on_json(SEG_A1, set_item(group(3), "objectId", 2**40)), _SEG1 + r", segGroups\[2\]: " + _RANGE),
    DataCase("negative rigid instance_reference", "ids", on_json(SCENES, set_item(rigid(0), "instance_reference", -1)), _RESCAN + r": rigid\[0\]: " + _RANGE),
    DataCase("fractional removed id", "ids", on_json(SCENES, set_item(rescan(1), "removed", [6.5])), r"rescan scan-a2: removed: " + _ID + r"6\.5"),
    DataCase("removed id 2^31", "ids", on_json(SCENES, set_item(rescan(1), "removed", [2**31])), r"rescan scan-a2: removed: " + _RANGE),
    DataCase("boolean nonrigid id", "ids", on_json(SCENES, set_item(rescan(1), "nonrigid", [True])), r"rescan scan-a2: nonrigid: " + _ID + "True"),
    DataCase("short-form rigid id not a number", "ids", on_json(SCENES, set_item(rescan(0, 1), "rigid", ["x"])), r"scene ref-t, rescan scan-t1: rigid: " + _ID + "'x'"),
    DataCase("negative relationship subject", "ids", on_json(RELS, set_item(rel(0), 0, -6)), r"scan ref-a, relationships\[0\]: a subject id must be in 0\.\."),
    DataCase("fractional relationship object", "ids", on_json(RELS, set_item(rel(0), 1, 4.5)), r"scan ref-a, relationships\[0\]: expected an object id, got 4\.5"),
    DataCase("negative rel_index", "ids", on_json(RELS, set_item(rel(0), 2, -1)), r"scan ref-a, relationships\[0\]: a rel_index must be in 0\.\.40"),
    DataCase("rel_index past the last predicate", "ids", on_json(RELS, set_item(rel(0), 2, 41)), r"scan ref-a, relationships\[0\]: a rel_index must be in 0\.\.40, got 41"),
    DataCase("negative ambiguity id", "ids", on_json(SCENES, set_item(lambda d: d[0], "ambiguity", [[{"instance_source": -1, "instance_target": 3}]])), r"scene ref-a: ambiguity: " + _RANGE),
]  # fmt: skip

_PLAIN = r"is not a plain name"
PATHS = [
    DataCase("absolute scan id", "paths", on_json(SCENES, set_item(lambda d: d[0], "reference", "/etc")), r"3RScan.json: scene\[0\]: scan id '/etc' " + _PLAIN, True),
    DataCase("rescan id ../outside", "paths", on_json(SCENES, set_item(rescan(0), "reference", "../outside")), r"3RScan.json: scene ref-a: scan id '\.\./outside' " + _PLAIN, True),
    DataCase("scan id ..", "paths", on_json(SCENES, set_item(rescan(0), "reference", "..")), r"scene ref-a: scan id '\.\.' " + _PLAIN),
    DataCase("scan id .", "paths", on_json(SCENES, set_item(lambda d: d[1], "reference", ".")), r"scene\[1\]: scan id '\.' " + _PLAIN),
    DataCase("scan id with a slash", "paths", on_json(SCENES, set_item(rescan(1), "reference", "scan/a2")), r"scene ref-a: scan id 'scan/a2' " + _PLAIN),
    DataCase("scan id with a NUL", "paths", on_json(SCENES, set_item(rescan(1), "reference", "scan\x00a2")), r"scene ref-a: scan id 'scan\\x00a2' holds a control character"),
    DataCase("scan id with a drive colon", "paths", on_json(SCENES, set_item(lambda d: d[0], "reference", "c:ref-a")), r"scene\[0\]: scan id 'c:ref-a' " + _PLAIN),
    DataCase("empty scan id", "paths", on_json(SCENES, set_item(lambda d: d[1], "reference", "")), r"scene\[1\]: scan id '' is empty"),
    DataCase("scan id of 300 characters", "paths", on_json(SCENES, set_item(lambda d: d[1], "reference", "r" * 300)), r"scene\[1\]: scan id 'r+\.\.\.r+' is longer than a file name"),
    DataCase("objects.json scan ../x", "paths", on_json(OBJECTS, set_item(lambda d: d["scans"][0], "scan", "../x")), r"objects.json: scans\[0\]: scan id '\.\./x' " + _PLAIN),
    DataCase("relationships.json absolute scan", "paths", on_json(RELS, set_item(lambda d: d["scans"][1], "scan", "/tmp/scan-a1")), r"relationships.json: scans\[1\]: scan id '/tmp/scan-a1' " + _PLAIN),
]  # fmt: skip

_OUT = r"leads out of the data set root"
_LOOP = r"cannot open \(Too many levels of symbolic links\)"
SYMLINKS = [
    DataCase("scan folder a link out of the root", "symlinks", link_out("scan-a1"), r"scan-a1/semseg.v2.json: " + _OUT, True),
    DataCase("semseg.v2.json a link out of the root", "symlinks", link_out(SEG_REF), r"ref-a/semseg.v2.json: " + _OUT),
    DataCase("3DSSG folder a link out of the root", "symlinks", link_out("3DSSG"), r"3DSSG/objects.json: " + _OUT, True),
    DataCase("3RScan.json a link out of the root", "symlinks", link_out(SCENES), r"3RScan.json: " + _OUT),
    DataCase("semseg.v2.json a link to /dev/zero", "symlinks", both(remove(SEG_A1), lambda r: os.symlink("/dev/zero", r / SEG_A1)), r"scan-a1/semseg.v2.json: " + _OUT),
    DataCase("semseg.v2.json a link to itself", "symlinks", self_loop(SEG_A1), r"scan-a1/semseg.v2.json: " + _LOOP, True),
    DataCase("two links to each other", "symlinks", two_link_loop(OBJECTS), r"objects.json: " + _LOOP),
    DataCase("scan folder a link to itself", "symlinks", self_loop("scan-a2"), r"scan-a2/semseg.v2.json: " + _LOOP),
    DataCase("dangling link for relationships.json", "symlinks", dangling(RELS), r"relationships.json: file not found"),
]  # fmt: skip

_DEEP = r"JSON nested too deeply to be a 3RScan file"
_LIMIT = r"314572800 bytes, more than the limit of 268435456"
SIZES = [
    DataCase("3RScan.json nested 100k deep", "deep and huge JSON", on_bytes(SCENES, lambda b: nested(100_000).encode()), r"3RScan.json: " + _DEEP, True),
    DataCase("an attribute nested 5000 deep", "deep and huge JSON", replace_text(OBJECTS, '"white"', nested(5000)), r"objects.json: " + _DEEP),
    DataCase("a box nested 3000 deep", "deep and huge JSON", replace_text(SEG_A1, '"obb"', '"deep": ' + nested(3000) + ', "obb"'), r"scan-a1/semseg.v2.json: " + _DEEP),
    DataCase("a relationship nested 2000 deep", "deep and huge JSON", replace_text(RELS, '"standing on"', nested(2000)), r"relationships.json: " + _DEEP),
    DataCase("300 MiB objects.json", "deep and huge JSON", sparse(OBJECTS), r"objects.json: " + _LIMIT, True),
    DataCase("300 MiB semseg.v2.json", "deep and huge JSON", sparse(SEG_A1), r"scan-a1/semseg.v2.json: " + _LIMIT),
    DataCase("4 GiB 3RScan.json", "deep and huge JSON", sparse(SCENES, 4 * 2**30), r"3RScan.json: 4294967296 bytes, more than the limit"),
]  # fmt: skip

_SPECIAL = r"not a regular file"
FILE_KINDS = [
    DataCase("FIFO for semseg.v2.json", "file kinds", fifo(SEG_A1), r"scan-a1/semseg.v2.json: " + _SPECIAL + r" \(a FIFO\)", True),
    DataCase("FIFO for 3RScan.json", "file kinds", fifo(SCENES), r"3RScan.json: " + _SPECIAL + r" \(a FIFO\)"),
    DataCase("FIFO for objects.json", "file kinds", fifo(OBJECTS), r"objects.json: " + _SPECIAL + r" \(a FIFO\)"),
    DataCase("character device for objects.json", "file kinds", char_device(OBJECTS), r"objects.json: " + _SPECIAL + r" \(a (character device|FIFO)\)", True),
    DataCase("folder for relationships.json", "file kinds", folder(RELS), r"relationships.json: " + _SPECIAL + r" \(a folder\)"),
    DataCase("folder for 3RScan.json", "file kinds", folder(SCENES), r"3RScan.json: " + _SPECIAL + r" \(a folder\)"),
    DataCase("missing semseg.v2.json", "file kinds", remove(SEG_A1), r"scan-a1/semseg.v2.json: file not found"),
    DataCase("missing objects.json", "file kinds", remove(OBJECTS), r"objects.json: file not found"),
]  # fmt: skip

_MALFORMED = r"malformed JSON"
_UTF8 = r"not UTF-8 text"
CONTENT = [
    DataCase("truncated 3RScan.json", "file content", on_bytes(SCENES, truncate), r"3RScan.json: " + _MALFORMED, True),
    DataCase("truncated objects.json", "file content", on_bytes(OBJECTS, truncate), r"objects.json: " + _MALFORMED),
    DataCase("truncated semseg.v2.json", "file content", on_bytes(SEG_A1, truncate), r"scan-a1/semseg.v2.json: " + _MALFORMED),
    DataCase("empty 3RScan.json", "file content", on_bytes(SCENES, empty), r"3RScan.json: " + _MALFORMED + r" \(Expecting value at line 1\)"),
    DataCase("empty objects.json", "file content", on_bytes(OBJECTS, empty), r"objects.json: " + _MALFORMED),
    DataCase("empty relationships.json", "file content", on_bytes(RELS, empty), r"relationships.json: " + _MALFORMED),
    DataCase("gzip bytes for 3RScan.json", "file content", on_bytes(SCENES, as_gzip), r"3RScan.json: " + _UTF8, True),
    DataCase("random bytes for semseg.v2.json", "file content", on_bytes(SEG_A1, random_bytes), r"scan-a1/semseg.v2.json: " + _UTF8),
    DataCase("Latin-1 label in objects.json", "file content", on_bytes(OBJECTS, latin1_label), r"objects.json: " + _UTF8),
    DataCase("UTF-16 3RScan.json", "file content", on_bytes(SCENES, utf16), r"3RScan.json: " + _UTF8),
    DataCase("NUL bytes for relationships.json", "file content", on_bytes(RELS, nul_bytes), r"relationships.json: " + _MALFORMED),
    DataCase("3RScan.json is null", "file content", on_bytes(SCENES, lambda b: b"null"), r"3RScan.json: expected a list of scenes"),
]  # fmt: skip

_NOT_OBJ = r"is not an object of the scan"
RELATIONS = [
    DataCase("relationship subject missing", "relationships", on_json(RELS, set_item(rel(0), 0, 99)), r"scan ref-a, relationships\[0\]: subject 99 " + _NOT_OBJ, True),
    DataCase("relationship object missing", "relationships", on_json(RELS, set_item(rel(1), 1, 42)), r"scan ref-a, relationships\[1\]: object 42 " + _NOT_OBJ),
    DataCase("relationship to an object of another scan", "relationships", on_json(RELS, set_item(rel(0), 1, 20)), r"scan ref-a, relationships\[0\]: object 20 " + _NOT_OBJ),
    DataCase("relationship in a rescan to a removed object", "relationships", on_json(RELS, lambda d: d["scans"][2]["relationships"].append([6, 4, 15, "standing on"])), r"scan scan-a2, relationships\[0\]: subject 6 " + _NOT_OBJ),
    DataCase("relationship name differs from its index", "relationships", on_json(RELS, set_item(rel(0), 3, "lying on")), r"scan ref-a: relationship \[6, 4, 15\] is named 'lying on', but rel_index 15 is 'standing on'"),
    DataCase("relationship of three items", "relationships", on_json(RELS, lambda d: rel(0)(d).__delitem__(3)), r"scan ref-a, relationships\[0\]: expected \[subject, object, rel_index, rel_name\]"),
    DataCase("relationship of five items", "relationships", on_json(RELS, lambda d: rel(0)(d).append(1.0)), r"scan ref-a, relationships\[0\]: expected \[subject, object, rel_index, rel_name\]"),
]  # fmt: skip

_TWICE = r"appears more than once in the data set"
SCAN_REFS = [
    DataCase("rescan listed twice in a scene", "scans referenced twice or never", on_json(SCENES, lambda d: d[0]["scans"].append(json.loads(json.dumps(d[0]["scans"][1])))), r"scene ref-a: scan scan-a2 " + _TWICE, True),
    DataCase("rescan of one scene the reference of another", "scans referenced twice or never", on_json(SCENES, set_item(rescan(0, 1), "reference", "ref-a")), r"scene ref-t: scan ref-a " + _TWICE),
    DataCase("scene listed twice", "scans referenced twice or never", on_json(SCENES, lambda d: d.append(json.loads(json.dumps(d[1])))), r"scene ref-t: scan ref-t " + _TWICE),
    DataCase("a scan its own rescan", "scans referenced twice or never", on_json(SCENES, set_item(rescan(0, 1), "reference", "ref-t")), r"scene ref-t: scan ref-t " + _TWICE),
    DataCase("objects.json scan of no scene", "scans referenced twice or never", add_ghost_scan(OBJECTS, "objects"), r"objects.json: scan ghost is a scan of no scene of .*3RScan.json \(1 such scans\)", True),
    DataCase("relationships.json scan of no scene", "scans referenced twice or never", add_ghost_scan(RELS, "relationships"), r"relationships.json: scan ghost is a scan of no scene"),
    DataCase("scene scan missing from objects.json", "scans referenced twice or never", on_json(OBJECTS, lambda d: d["scans"].pop()), r"objects.json: no entry for scan scan-t1"),
    DataCase("one scan's boxes in another's folder", "scans referenced twice or never", copy_semseg("ref-a", "ref-t"), r"ref-t/semseg.v2.json: holds the boxes of scan 'ref-a' \('scan_id'\), not of scan ref-t", True),
    DataCase("scan folder missing", "scans referenced twice or never", remove("scan-t1"), r"scan-t1/semseg.v2.json: file not found"),
]  # fmt: skip

_REF_LACKS = r"which the reference scan does not hold"
CONTRADICTIONS = [
    DataCase("removed object still in the rescan", "changes contradicting the scans", on_json(SCENES, set_item(rescan(1), "removed", [5, 6])), r"scene ref-a, rescan scan-a2: 'removed' lists object 5, which is still present in the rescan", True),
    DataCase("removed object not in the reference", "changes contradicting the scans", on_json(SCENES, set_item(rescan(1), "removed", [6, 55])), r"rescan scan-a2: 'removed' lists object 55, " + _REF_LACKS),
    DataCase("removed object only in the rescan", "changes contradicting the scans", on_json(SCENES, set_item(rescan(0), "removed", [20])), r"rescan scan-a1: 'removed' lists object 20, " + _REF_LACKS),
    DataCase("moved object not in the reference", "changes contradicting the scans", on_json(SCENES, lambda d: rigid(0)(d).update(instance_reference=77, instance_rescan=77)), r"rescan scan-a1: 'rigid' lists object 77, " + _REF_LACKS),
    DataCase("nonrigid object not in the reference", "changes contradicting the scans", on_json(SCENES, set_item(rescan(1), "nonrigid", [66])), r"rescan scan-a2: 'nonrigid' lists object 66, " + _REF_LACKS),
    DataCase("short-form moved object not in the reference", "changes contradicting the scans", on_json(SCENES, set_item(rescan(0, 1), "rigid", [3, 123])), r"scene ref-t, rescan scan-t1: 'rigid' lists object 123"),
    DataCase("object both deformed and removed", "changes contradicting the scans", on_json(SCENES, set_item(rescan(1), "nonrigid", [6])), r"rescan scan-a2: 'nonrigid' and 'removed' both list object 6"),
    DataCase("instance_rescan differs from instance_reference", "changes contradicting the scans", on_json(SCENES, set_item(rigid(0), "instance_rescan", 5)), _RESCAN + r": rigid object 3: instance_rescan 5 differs"),
]  # fmt: skip

_T = "wrong types"
WRONG_TYPES = [
    DataCase("3RScan.json an object", _T, on_json(SCENES, lambda d: '{"scenes": []}'), r"3RScan.json: expected a list of scenes", True),
    DataCase("scene entry a string", _T, on_json(SCENES, lambda d: d.__setitem__(1, "ref-t")), r"3RScan.json: scene\[1\]: expected a JSON object, got str"),
    DataCase("scene reference null", _T, on_json(SCENES, set_item(lambda d: d[1], "reference", None)), r"scene\[1\]: a scan id must be a string, got None"),
    DataCase("scene reference a number", _T, on_json(SCENES, set_item(lambda d: d[0], "reference", 5)), r"scene\[0\]: a scan id must be a string, got 5"),
    DataCase("split a number", _T, on_json(SCENES, set_item(lambda d: d[0], "type", 3)), r"scene ref-a: 'type' is 3, expected one of"),
    DataCase("split an unknown name", _T, on_json(SCENES, set_item(lambda d: d[0], "type", "training")), r"scene ref-a: 'type' is 'training', expected one of"),
    DataCase("split a list", _T, on_json(SCENES, set_item(lambda d: d[0], "type", ["train"])), r"scene ref-a: 'type' is \['train'\]"),
    DataCase("rescans an object", _T, on_json(SCENES, set_item(lambda d: d[0], "scans", {})), r"scene ref-a: 'scans' must be a list"),
    DataCase("rescans missing", _T, on_json(SCENES, lambda d: d[1].pop("scans")), r"scene ref-t: missing key 'scans'"),
    DataCase("rescan entry a number", _T, on_json(SCENES, lambda d: d[0]["scans"].__setitem__(1, 7)), r"scene ref-a: expected a JSON object, got int"),
    DataCase("rigid an object", _T, on_json(SCENES, set_item(rescan(0), "rigid", {})), _RESCAN + r": 'rigid' must be a list"),
    DataCase("rigid entries of both forms", _T, on_json(SCENES, lambda d: rescan(0)(d)["rigid"].append(4)), _RESCAN + r": rigid\[3\]: expected a JSON object, got int"),
    DataCase("nonrigid a string", _T, on_json(SCENES, set_item(rescan(1), "nonrigid", "6")), r"rescan scan-a2: 'nonrigid' must be a list"),
    DataCase("removed a number", _T, on_json(SCENES, set_item(rescan(1), "removed", 6)), r"rescan scan-a2: 'removed' must be a list"),
    DataCase("ambiguity an object", _T, on_json(SCENES, set_item(lambda d: d[0], "ambiguity", {})), r"scene ref-a: 'ambiguity' must be a list"),
    DataCase("ambiguity group a string", _T, on_json(SCENES, set_item(lambda d: d[0], "ambiguity", ["3-4"])), r"scene ref-a: each ambiguity group must be a list"),
    DataCase("ambiguity entry without its source", _T, on_json(SCENES, set_item(lambda d: d[0], "ambiguity", [[{"instance_target": 3}]])), r"scene ref-a: ambiguity: missing key 'instance_source'"),
    DataCase("objects.json a list", _T, on_json(OBJECTS, lambda d: "[]"), r"objects.json: expected a JSON object, got list"),
    DataCase("objects.json scans an object", _T, on_json(OBJECTS, set_item(lambda d: d, "scans", {})), r"objects.json: 'scans' must be a list"),
    DataCase("scan entry without objects", _T, on_json(OBJECTS, lambda d: d["scans"][0].pop("objects")), r"objects.json: scan ref-a: missing key 'objects'"),
    DataCase("objects an object", _T, on_json(OBJECTS, set_item(lambda d: d["scans"][0], "objects", {})), r"objects.json: scan ref-a: 'objects' must be a list"),
    DataCase("object entry a string", _T, on_json(OBJECTS, lambda d: d["scans"][0]["objects"].__setitem__(0, "wall")), _OBJ_A + r", objects\[0\]: expected a JSON object, got str"),
    DataCase("label a number", _T, on_json(OBJECTS, set_item(obj(2), "label", 7)), _OBJ_A + r", object 3: 'label' must be a string, got 7", True),
    DataCase("label an unknown class", _T, on_json(OBJECTS, set_item(obj(2), "label", "spaceship")), _OBJ_A + r", object 3: .*'spaceship'"),
    DataCase("label empty", _T, on_json(OBJECTS, set_item(obj(2), "label", "")), _OBJ_A + r", object 3: .*''"),
    DataCase("attributes a list", _T, on_json(OBJECTS, set_item(obj(2), "attributes", ["white"])), _OBJ_A + r", object 3: 'attributes' must be an object"),
    DataCase("attribute values a string", _T, on_json(OBJECTS, set_item(obj(2), "attributes", {"color": "white"})), _OBJ_A + r", object 3: attributes\['color'\] must be a list"),
    DataCase("attribute value a number", _T, on_json(OBJECTS, set_item(obj(2), "attributes", {"color": [1]})), _OBJ_A + r", object 3: a value of attributes\['color'\] must be a string, got 1"),
    DataCase("attribute value unknown", _T, on_json(OBJECTS, set_item(obj(2), "attributes", {"color": ["ultraviolet"]})), _OBJ_A + r", object 3: unknown attribute 'color:ultraviolet'"),
    DataCase("state unknown", _T, on_json(OBJECTS, set_item(obj(4), "attributes", {"state": ["levitating"]})), _OBJ_A + r", object 5: unknown attribute 'state:levitating'"),
    DataCase("relationships.json scans a string", _T, on_json(RELS, set_item(lambda d: d, "scans", "ref-a")), r"relationships.json: 'scans' must be a list"),
    DataCase("relationships an object", _T, on_json(RELS, set_item(lambda d: d["scans"][0], "relationships", {})), r"relationships.json: scan ref-a: 'relationships' must be a list"),
    DataCase("relationship an object", _T, on_json(RELS, lambda d: d["scans"][0]["relationships"].__setitem__(0, {"subject": 6})), r"scan ref-a, relationships\[0\]: expected \[subject, object, rel_index, rel_name\]"),
    DataCase("rel_name a number", _T, on_json(RELS, set_item(rel(0), 3, 15)), r"scan ref-a, relationships\[0\]: rel_name must be a string, got 15"),
    DataCase("segGroups an object", _T, on_json(SEG_A1, set_item(lambda d: d, "segGroups", {})), r"scan-a1/semseg.v2.json: 'segGroups' must be a list"),
    DataCase("semseg.v2.json a list", _T, on_json(SEG_A1, lambda d: "[]"), r"scan-a1/semseg.v2.json: expected a JSON object, got list"),
    DataCase("segGroup a list", _T, on_json(SEG_A1, lambda d: d["segGroups"].__setitem__(0, [1])), _SEG1 + r", segGroups\[0\]: expected a JSON object, got list"),
    DataCase("box missing", _T, on_json(SEG_A1, lambda d: group(4)(d).pop("obb")), _SEG1 + r", object 4: missing key 'obb'"),
    DataCase("box a list", _T, on_json(SEG_A1, set_item(group(4), "obb", [0, 0, 0])), _SEG1 + r", object 4: expected a JSON object, got list"),
    DataCase("centroid of 2 numbers", _T, on_json(SEG_A1, set_item(obb(4), "centroid", [0, 0])), _SEG1 + r", object 4, obb\.centroid: expected a list of 3 numbers"),
    DataCase("centroid strings", _T, on_json(SEG_A1, set_item(obb(4), "centroid", ["1", "2", "3"])), _SEG1 + r", object 4, obb\.centroid: expected numbers", True),
    DataCase("centroid NaN", _T, on_json(SEG_A1, set_item(obb(4), "centroid", [float("nan"), 0, 0])), _SEG1 + r", object 4, obb\.centroid: holds a non-finite number"),
    DataCase("negative extent", _T, on_json(SEG_A1, set_item(obb(4), "axesLengths", [1, -1, 1])), r"scan-a1/semseg.v2.json: scan scan-a1: object 4: 'obb\.axesLengths' is negative"),
    DataCase("infinite extent", _T, on_json(SEG_A1, set_item(obb(4), "axesLengths", [1, float("inf"), 1])), _SEG1 + r", object 4, obb\.axesLengths: holds a non-finite number"),
    DataCase("box axes of 8 numbers", _T, on_json(SEG_A1, set_item(obb(4), "normalizedAxes", [1, 0, 0, 0, 1, 0, 0, 0])), _SEG1 + r", object 4, obb\.normalizedAxes: expected a list of 9 numbers"),
    DataCase("box axes scaled", _T, on_json(SEG_A1, set_item(obb(4), "normalizedAxes", [2, 0, 0, 0, 2, 0, 0, 0, 2])), r"scan-a1/semseg.v2.json: scan scan-a1: object 4: 'obb\.normalizedAxes'"),
    DataCase("box axes a reflection", _T, on_json(SEG_A1, set_item(obb(4), "normalizedAxes", [-1, 0, 0, 0, 1, 0, 0, 0, 1])), r"scan-a1/semseg.v2.json: scan scan-a1: object 4: 'obb\.normalizedAxes' is a reflection"),
    DataCase("box a million metres away", _T, on_json(SEG_A1, set_item(obb(4), "centroid", [1e6, 0, 0])), r"scan-a1/semseg.v2.json: scan scan-a1: object 4: 'obb\.centroid' holds 1e\+06 m"),
    DataCase("semseg scan_id a number", _T, on_json(SEG_A1, set_item(lambda d: d, "scan_id", 7)), r"scan-a1/semseg.v2.json: holds the boxes of scan 7"),
]  # fmt: skip

_V = "valid"
VALID = [
    DataCase("the tiny folder as it is", _V, lambda root: None, None, True),
    DataCase("every relationship list empty", _V, on_json(RELS, every_relationship_list_empty), None, True),
    DataCase("no relationships.json", _V, remove(RELS), None),
    DataCase("a scene with no rescans", _V, add_validation_scene, None, True),
    DataCase("unicode scan id", _V, rename_scan("ref-t", "réf-t-ü✓"), None, True),
    DataCase("unicode lexical attributes", _V, on_json(OBJECTS, lexical_unicode), None),
    DataCase("object ids as JSON integers", _V, on_json(OBJECTS, ids_as_ints), None),
    DataCase("object ids as integral floats", _V, on_json(OBJECTS, ids_as_integral_floats), None),
    DataCase("the largest id, 2^31 - 1", _V, both(on_json(OBJECTS, max_id), on_json("ref-t/semseg.v2.json", max_id_box)), None),
    DataCase("scan folders under scans/", _V, nest_scans, None, True),
    DataCase("a link inside the root", _V, link_inside("scan-a1"), None, True),
    DataCase("the root a link", _V, root_behind_link, None, True),
    DataCase("a removed object also moved", _V, on_json(SCENES, moved_and_removed), None),
    DataCase("a removed object listed twice", _V, on_json(SCENES, set_item(rescan(1), "removed", [6, 6])), None),
    DataCase("a moved object listed twice, same motion", _V, on_json(SCENES, rigid_twice_same_motion), None),
    DataCase("no ambiguity key", _V, on_json(SCENES, lambda d: d[0].pop("ambiguity")), None),
    DataCase("unknown keys", _V, on_json(SCENES, add_unknown_keys), None),
    DataCase("a transform within the rigid tolerance", _V, scan_transform(matrix(noisy)), None),
    DataCase("numbers in exponent notation", _V, replace_text(SCENES, "2.0,\n     1.0,\n     0.0,\n     1.0\n    ],\n    \"rigid\"", "2e0,\n     1E0,\n     0.0,\n     1.0\n    ],\n    \"rigid\""), None),
    DataCase("two relations between the same objects", _V, on_json(RELS, swap_relationship), None),
]  # fmt: skip

#: Every case, the malformed ones first.
CASES: list[DataCase] = [
    *TRANSFORMS,
    *DUPLICATES,
    *IDS,
    *PATHS,
    *SYMLINKS,
    *SIZES,
    *FILE_KINDS,
    *CONTENT,
    *RELATIONS,
    *SCAN_REFS,
    *CONTRADICTIONS,
    *WRONG_TYPES,
    *VALID,
]
MALFORMED = [c for c in CASES if c.message is not None]
CATEGORIES = sorted({c.category for c in MALFORMED})


def build(case: DataCase, tiny: Path, dest: Path) -> Path:
    """A copy of ``tiny`` under ``dest`` with ``case``'s edit: the root to read."""
    root = copy_tiny(tiny, dest)
    case.edit(root)
    return root
