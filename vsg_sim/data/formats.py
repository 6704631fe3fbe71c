"""The 3RScan / 3DSSG folder layout: file names, the error type and the JSON parsing helpers.

A data set root holds::

    <root>/3RScan.json                      scenes: reference, split ("type"), rescans
    <root>/3DSSG/objects.json               per scan: objects (id, label, attributes ...)
    <root>/3DSSG/relationships.json         per scan: [subject, object, rel_index, rel_name]
    <root>/3DSSG/{classes,relationships,attributes}.txt
    <root>/<scan_id>/semseg.v2.json         per scan: oriented boxes (or <root>/scans/<scan_id>/)

Matrices are 16 numbers in column-major order. Every problem is reported as
:class:`DatasetError` naming the file, scan and object.
"""

from __future__ import annotations

import json
import math
import os
import reprlib
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import read_regular_file
from vsg_sim.data.scene import MAX_INSTANCE_ID, plain_name_problem, rigid_problem

SCENES_FILE = "3RScan.json"
SSG_DIR = "3DSSG"
OBJECTS_FILE = f"{SSG_DIR}/objects.json"
RELATIONSHIPS_FILE = f"{SSG_DIR}/relationships.json"
SEMSEG_FILE = "semseg.v2.json"
#: 3DSSG attribute categories that are not part of the 93 attributes.
IGNORED_ATTRIBUTE_CATEGORIES = frozenset({"lexical"})
#: Environment variable and default of the size limit of one JSON file (MiB).
MAX_JSON_MB_ENV = "VSG_SIM_MAX_JSON_MB"
DEFAULT_MAX_JSON_MB = 256

_SHORT_REPR = reprlib.Repr()
_SHORT_REPR.maxlevel = 3
_SHORT_REPR.maxstring = 40
_SHORT_REPR.maxother = 40
_SHORT_REPR.maxlong = 24


class DatasetError(ValueError):
    """A 3RScan-format data set is missing a file or holds malformed content."""


class DatasetWarning(UserWarning):
    """Content that is read, with a stated choice, although it is ambiguous (real 3RScan quirks)."""


def read_json(path: Path, max_bytes: int | None = None, root: str | None = None) -> Any:
    """Parse the JSON file at ``path``; every failure is one :class:`DatasetError` line.

    Only a regular file is read (a FIFO, a device or a folder in its place is refused without
    blocking), at most ``max_bytes`` (default :func:`max_json_bytes`), nested no deeper than
    Python's recursion limit allows the parser (about 1,000 levels; 3RScan files need 6).
    With ``root`` (a resolved folder, :func:`os.path.realpath`), a file whose path resolves
    outside it (a symbolic link out of the data set) is refused before it is opened.
    """
    if root is not None:
        check_inside(path, root)
    limit = max_json_bytes() if max_bytes is None else max_bytes
    data = read_regular_file(
        path, limit, DatasetError, f"raise ${MAX_JSON_MB_ENV} if it is genuine"
    )
    try:
        return json.loads(data.decode("utf-8"))
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: malformed JSON ({exc.msg} at line {exc.lineno})") from None
    except UnicodeDecodeError as exc:
        raise DatasetError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except RecursionError:
        raise DatasetError(f"{path}: JSON nested too deeply to be a 3RScan file") from None
    except ValueError as exc:  # e.g. an integer literal of more than 4,300 digits
        raise DatasetError(f"{path}: malformed JSON ({exc})") from None
    except MemoryError:
        raise DatasetError(f"{path}: not enough memory to parse {len(data)} bytes") from None


def check_inside(path: Path, root: str) -> None:
    """Refuse ``path`` if it resolves outside the resolved folder ``root`` (a symbolic link
    of the data set that leads out of it; a link loop is left to the open, which names it)."""
    real = os.path.realpath(path)
    if real != root and not real.startswith(root.rstrip(os.sep) + os.sep):
        raise DatasetError(
            f"{path}: leads out of the data set root {root} (a symbolic link to {real}); "
            "copy the file into the data set or link the whole data set folder instead"
        )


def max_json_bytes() -> int:
    """The size limit of one JSON file: ``$VSG_SIM_MAX_JSON_MB`` MiB, default 256 MiB.

    The largest real 3DSSG file is a few tens of MB; the limit keeps a stray huge file from
    exhausting memory (parsed JSON takes about ten times its size).
    """
    text = os.environ.get(MAX_JSON_MB_ENV)
    if text is None:
        return DEFAULT_MAX_JSON_MB * 2**20
    try:
        mb = float(text)
    except ValueError:
        mb = -1.0
    if not (math.isfinite(mb) and mb > 0):
        raise DatasetError(f"${MAX_JSON_MB_ENV} must be a positive number of MiB, got {text!r}")
    return int(mb * 2**20)


def show(value: Any) -> str:
    """A short, bounded ``repr`` for error messages (never recurses deep, never huge)."""
    return _SHORT_REPR.repr(value)


def parse_matrix(values: Any, where: str) -> np.ndarray:
    """16 finite numbers in column-major order -> (4, 4) float64."""
    if not isinstance(values, list) or len(values) != 16:
        n = len(values) if isinstance(values, list) else type(values).__name__
        raise DatasetError(f"{where}: transform must be a list of 16 numbers, got {n}")
    if not all(type(v) in (int, float) for v in values):
        raise DatasetError(f"{where}: transform holds a non-number: {show(values)}")
    try:
        arr = np.array(values, dtype=np.float64)
    except OverflowError:
        raise DatasetError(f"{where}: transform holds a number out of range") from None
    if not np.isfinite(arr).all():
        raise DatasetError(f"{where}: transform holds a non-finite number")
    return arr.reshape(4, 4, order="F")


def parse_rigid_transform(values: Any, where: str) -> np.ndarray:
    """:func:`parse_matrix` of a rigid motion (see :func:`~vsg_sim.data.scene.rigid_problem`)."""
    matrix = parse_matrix(values, where)
    problem = rigid_problem(matrix)
    if problem is not None:
        raise DatasetError(f"{where}: transform {problem}")
    return matrix


def matrix_to_list(matrix: np.ndarray) -> list[float]:
    """(4, 4) -> 16 column-major numbers rounded to 1e-9 (deterministic text)."""
    return [round(float(v), 9) for v in np.asarray(matrix, dtype=np.float64).flatten(order="F")]


def as_int(value: Any, where: str, what: str = "an integer id", high: int = MAX_INSTANCE_ID) -> int:
    """A JSON integer (or integral float, or decimal string as 3DSSG writes ids) in
    ``0..high``; anything else (bools, fractions, NaN, infinities, huge values) is refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise DatasetError(f"{where}: expected {what}, got {show(value)}")
    try:
        out = int(value)
    except (ValueError, OverflowError):  # "x", NaN, infinities, over 4,300 digits
        raise DatasetError(f"{where}: expected {what}, got {show(value)}") from None
    if isinstance(value, float) and out != value:
        raise DatasetError(f"{where}: expected {what}, got {show(value)}")
    if not 0 <= out <= high:
        raise DatasetError(f"{where}: {what} must be in 0..{high}, got {show(value)}")
    return out


def as_str(value: Any, where: str, what: str) -> str:
    if not isinstance(value, str):
        raise DatasetError(f"{where}: {what} must be a string, got {show(value)}")
    return value


def as_scan_id(value: Any, where: str) -> str:
    """A scan id: a string that is a plain file name (it names a folder under the root)."""
    scan_id = as_str(value, where, "a scan id")
    problem = plain_name_problem(scan_id)
    if problem is not None:
        raise DatasetError(f"{where}: scan id {show(scan_id)} {problem}")
    return scan_id


def as_vector(values: Any, n: int, where: str) -> list[float]:
    if not isinstance(values, list) or len(values) != n:
        raise DatasetError(f"{where}: expected a list of {n} numbers, got {show(values)}")
    if not all(type(v) in (int, float) for v in values):
        raise DatasetError(f"{where}: expected numbers, got {show(values)}")
    try:
        out = [float(v) for v in values]
    except OverflowError:  # an integer too large for a float
        raise DatasetError(f"{where}: holds a number out of range") from None
    if not all(np.isfinite(out)):
        raise DatasetError(f"{where}: holds a non-finite number")
    return out


def require(entry: Any, key: str, where: str) -> Any:
    if not isinstance(entry, dict):
        raise DatasetError(f"{where}: expected a JSON object, got {type(entry).__name__}")
    if key not in entry:
        raise DatasetError(f"{where}: missing key {key!r}")
    return entry[key]


def per_scan(doc: Any, key: str, path: Path) -> dict[str, Any]:
    """``{"scans": [{"scan": id, key: ...}]}`` -> ``{id: ...}``."""
    scans = require(doc, "scans", str(path))
    if not isinstance(scans, list):
        raise DatasetError(f"{path}: 'scans' must be a list")
    out: dict[str, Any] = {}
    for i, entry in enumerate(scans):
        scan_id = as_scan_id(require(entry, "scan", f"{path}: scans[{i}]"), f"{path}: scans[{i}]")
        if scan_id in out:
            raise DatasetError(f"{path}: scan {scan_id} appears twice")
        out[scan_id] = require(entry, key, f"{path}: scan {scan_id}")
    return out
