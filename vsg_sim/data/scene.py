"""The data model: object sets, relationships, scans (scene graphs), scenes and data sets.

Everything is a frozen dataclass of numpy arrays. One node order is used everywhere: objects
sorted by instance id. ``validate()`` raises :class:`ValueError` naming the scan, the object and
the field that is wrong; the reader calls it on everything it builds.

Coordinates of a :class:`Scan` are in that scan's own frame (as in ``semseg.v2.json``); a
:class:`RescanAnnotation` carries the 4x4 transform that maps rescan coordinates into the
reference frame (``p_ref = T @ p_rescan``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Split = Literal["train", "validation", "test"]
SPLITS: tuple[Split, ...] = ("train", "validation", "test")
RescanForm = Literal["full", "short"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Largest instance id accepted (3RScan ids are small positive integers; the int32 range).
MAX_INSTANCE_ID = 2**31 - 1
#: Largest coordinate, box extent or translation in metres. Indoor scans span a few tens of
#: metres; a larger number is a unit mistake (millimetres) or corrupt data, and would make the
#: simulator's occupancy grid of the room absurdly large.
MAX_COORDINATE = 200.0
#: Tolerance of the rigidity checks on |R^T R - I| and the last row (real 3RScan: under 2e-6).
RIGID_TOLERANCE = 1e-3
#: Characters a scan id must not hold: it names a folder under the data set root.
_PATH_CHARACTERS = frozenset("/\\:")


def plain_name_problem(name: str) -> str | None:
    """Why ``name`` cannot be a folder name under a data set root, or ``None`` if it can."""
    if not name:
        return "is empty"
    if name in (".", ".."):
        return "is not a plain name ('.' and '..' name other folders)"
    if bad := sorted(_PATH_CHARACTERS.intersection(name)):
        return f"is not a plain name (holds {''.join(bad)!r}, a path separator)"
    if any(ord(c) < 32 for c in name):
        return "holds a control character"
    if len(name.encode("utf-8", "surrogatepass")) > 255:
        return "is longer than a file name may be (255 bytes)"
    return None


def first_non_rigid(transforms: np.ndarray, tol: float = RIGID_TOLERANCE) -> tuple[int, str] | None:
    """The first of (K, 4, 4) homogeneous matrices that is not a rigid motion, with the reason.

    Rigid: finite, last row (0, 0, 0, 1) and a proper rotation (R^T R = I, det R = +1) within
    ``tol``, and a translation within :data:`MAX_COORDINATE`. Returns ``(k, reason)`` or
    ``None`` when all are rigid.
    """
    t = np.asarray(transforms, dtype=np.float64).reshape(-1, 4, 4)
    if not len(t):
        return None
    finite = np.asarray(np.isfinite(t).reshape(-1, 16).all(axis=1))
    safe = np.where(finite[:, None, None], t, 0.0)
    last = np.abs(safe[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1)
    r = safe[:, :3, :3]
    orth = np.abs(np.einsum("kji,kjl->kil", r, r) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(r)
    shift = np.abs(safe[:, :3, 3]).max(axis=1)
    bad = ~finite | (last > tol) | (orth > tol) | (det < 0) | (shift > MAX_COORDINATE)
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    if not finite[k]:
        return k, "holds a non-finite number"
    if last[k] > tol:
        row = ", ".join(f"{v:g}" for v in t[k, 3])
        return k, f"is not rigid: its last row is [{row}], expected [0, 0, 0, 1]"
    if orth[k] > tol:
        return k, (
            "is not rigid: its rotation part is scaled, sheared or singular "
            f"(max |R^T R - I| = {orth[k]:.3g}, tolerance {tol:g})"
        )
    if det[k] < 0:
        return k, "is a reflection, not a rotation (determinant -1)"
    return k, (
        f"translates by {shift[k]:.4g} m, beyond the {MAX_COORDINATE:g} m of an indoor scan "
        "(coordinates must be metres)"
    )


def rigid_problem(transform: np.ndarray, tol: float = RIGID_TOLERANCE) -> str | None:
    """Why a (4, 4) matrix is not a rigid motion (see :func:`first_non_rigid`), or ``None``."""
    found = first_non_rigid(np.asarray(transform)[None], tol)
    return None if found is None else found[1]


def _check_shape(arr: np.ndarray, shape: tuple[int, ...], where: str, name: str) -> None:
    if arr.shape != shape:
        raise ValueError(f"{where}: field {name!r} has shape {arr.shape}, expected {shape}")


def _check_finite(arr: np.ndarray, where: str, name: str, ids: np.ndarray | None = None) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        obj = f" object {int(ids[row])}" if ids is not None and arr.ndim >= 1 else ""
        raise ValueError(f"{where}:{obj} field {name!r} holds a non-finite value")


@dataclass(frozen=True)
class ObjectSet:
    """The objects of one scan, sorted by instance id. ``N`` objects, ``A`` attributes.

    Attributes:
        instance_ids: (N,) int64, strictly increasing 3RScan instance ids.
        class_ids: (N,) int64 indices into the data set's :class:`~vsg_sim.data.taxonomy.Taxonomy`.
        labels: N class labels (the text of ``class_ids``, kept for readable errors and output).
        attributes: (N, A) bool attribute multi-hot (3DSSG order, the state bits included).
        states: N frozensets of state values (the ``state`` attributes, compared as sets).
        centroids: (N, 3) float64 oriented-box centres, metres, in the scan's own frame.
        extents: (N, 3) float64 FULL box side lengths along the box axes, metres.
        rotations: (N, 3, 3) float64; column k is box axis k in the scan frame.
    """

    instance_ids: IntArray
    class_ids: IntArray
    labels: tuple[str, ...]
    attributes: BoolArray
    states: tuple[frozenset[str], ...]
    centroids: FloatArray
    extents: FloatArray
    rotations: FloatArray

    def __len__(self) -> int:
        return int(self.instance_ids.shape[0])

    def index_of(self) -> dict[int, int]:
        """Map instance id -> row."""
        return {int(i): k for k, i in enumerate(self.instance_ids)}

    def has_state(self) -> BoolArray:
        """(N,) bool: the object carries at least one state value."""
        return np.array([bool(s) for s in self.states], dtype=bool)

    def take(self, rows: np.ndarray) -> ObjectSet:
        """The subset at ``rows`` (must keep instance ids sorted)."""
        rows = np.asarray(rows, dtype=np.int64)
        return ObjectSet(
            instance_ids=self.instance_ids[rows],
            class_ids=self.class_ids[rows],
            labels=tuple(self.labels[int(r)] for r in rows),
            attributes=self.attributes[rows],
            states=tuple(self.states[int(r)] for r in rows),
            centroids=self.centroids[rows],
            extents=self.extents[rows],
            rotations=self.rotations[rows],
        )

    def validate(self, where: str = "object set", num_attributes: int | None = None) -> None:
        """Raise ``ValueError`` naming ``where``, the object and the field that is wrong."""
        n = len(self)
        _check_shape(self.instance_ids, (n,), where, "instance_ids")
        if self.instance_ids.dtype != np.int64:
            raise ValueError(f"{where}: field 'instance_ids' must be int64")
        diffs = np.diff(self.instance_ids)
        if (diffs == 0).any():
            dup = int(self.instance_ids[1:][diffs == 0][0])
            raise ValueError(f"{where}: object {dup}: duplicate instance id")
        if (diffs < 0).any():
            raise ValueError(f"{where}: field 'instance_ids' is not sorted")
        if (
            n
            and not 0 <= int(self.instance_ids[0]) <= int(self.instance_ids[-1]) <= MAX_INSTANCE_ID
        ):
            raise ValueError(
                f"{where}: field 'instance_ids' holds an id outside 0..{MAX_INSTANCE_ID}"
            )
        _check_shape(self.class_ids, (n,), where, "class_ids")
        if len(self.labels) != n:
            raise ValueError(
                f"{where}: field 'labels' has {len(self.labels)} entries, expected {n}"
            )
        if len(self.states) != n:
            raise ValueError(
                f"{where}: field 'states' has {len(self.states)} entries, expected {n}"
            )
        a = num_attributes if num_attributes is not None else self.attributes.shape[-1]
        _check_shape(self.attributes, (n, a), where, "attributes")
        _check_shape(self.centroids, (n, 3), where, "centroids")
        _check_shape(self.extents, (n, 3), where, "extents")
        _check_shape(self.rotations, (n, 3, 3), where, "rotations")
        ids = self.instance_ids
        _check_finite(self.centroids, where, "centroids", ids)
        _check_finite(self.extents, where, "extents", ids)
        _check_finite(self.rotations.reshape(n, 9), where, "rotations", ids)
        if (self.extents < 0).any():
            row = int(np.argwhere(self.extents < 0)[0][0])
            raise ValueError(f"{where}: object {int(ids[row])}: field 'extents' is negative")
        for name, values in (("centroids", self.centroids), ("extents", self.extents)):
            far = np.abs(values).max(axis=1, initial=0.0) > MAX_COORDINATE
            if far.any():
                row = int(np.argmax(far))
                raise ValueError(
                    f"{where}: object {int(ids[row])}: field {name!r} holds "
                    f"{np.abs(values[row]).max():.4g} m, beyond the {MAX_COORDINATE:g} m of an "
                    "indoor scan (coordinates must be metres)"
                )
        if n:
            gram = np.einsum("nji,njk->nik", self.rotations, self.rotations)
            err = np.abs(gram - np.eye(3)).reshape(n, 9).max(axis=1)
            if (err > RIGID_TOLERANCE).any():
                row = int(np.argmax(err))
                raise ValueError(
                    f"{where}: object {int(ids[row])}: field 'rotations' is not orthonormal"
                )
            mirrored = np.linalg.det(self.rotations) < 0
            if mirrored.any():
                row = int(np.argmax(mirrored))
                raise ValueError(
                    f"{where}: object {int(ids[row])}: field 'rotations' is a reflection "
                    "(left-handed box axes, determinant -1)"
                )


@dataclass(frozen=True)
class Relationships:
    """Directed semantic relationships ``subject --predicate--> object`` of one scan (R triples).

    Attributes:
        subjects: (R,) int64 instance ids.
        objects: (R,) int64 instance ids.
        predicates: (R,) int64 3DSSG relationship indices (0 = none).
    """

    subjects: IntArray
    objects: IntArray
    predicates: IntArray

    @staticmethod
    def empty() -> Relationships:
        z = np.zeros(0, dtype=np.int64)
        return Relationships(z, z.copy(), z.copy())

    def __len__(self) -> int:
        return int(self.subjects.shape[0])

    def validate(
        self, instance_ids: np.ndarray, where: str, num_predicates: int | None = None
    ) -> None:
        r = len(self)
        for name in ("subjects", "objects", "predicates"):
            _check_shape(getattr(self, name), (r,), where, name)
        for name in ("subjects", "objects"):
            missing = ~np.isin(getattr(self, name), instance_ids)
            if missing.any():
                k = int(np.argmax(missing))
                i = int(getattr(self, name)[k])
                raise ValueError(
                    f"{where}: relationship {k} ({name[:-1]} {i}) names object {i}, "
                    "which the scan does not hold"
                )
        if r and (self.predicates < 0).any():
            raise ValueError(f"{where}: field 'predicates' holds a negative index")
        if r and num_predicates is not None and (self.predicates >= num_predicates).any():
            k = int(np.argmax(self.predicates >= num_predicates))
            raise ValueError(
                f"{where}: relationship {k} has predicate {int(self.predicates[k])}, "
                f"outside 0..{num_predicates - 1}"
            )


@dataclass(frozen=True)
class Scan:
    """A scene graph of one scan: objects (nodes) and relationships (edges)."""

    scan_id: str
    objects: ObjectSet
    relationships: Relationships

    def validate(
        self, num_attributes: int | None = None, num_predicates: int | None = None
    ) -> None:
        where = f"scan {self.scan_id}"
        if (problem := plain_name_problem(self.scan_id)) is not None:
            raise ValueError(f"{where}: the scan id {problem}")
        if len(self.objects) == 0:
            raise ValueError(f"{where}: the scan holds no objects")
        self.objects.validate(where, num_attributes)
        self.relationships.validate(self.objects.instance_ids, where, num_predicates)


@dataclass(frozen=True)
class RescanAnnotation:
    """3RScan change annotations of one rescan, relative to its reference scan.

    Attributes:
        scan_id: the rescan's id.
        form: ``"full"`` (train/validation rescans) or ``"short"`` (test rescans: only the
            moved ids, no transforms, no removed/nonrigid lists).
        transform: (4, 4) rescan -> reference transform, or ``None`` in the short form.
        rigid_ids: (K,) int64 ids listed as rigidly moved.
        rigid_transforms: (K, 4, 4) per-object transforms (reference frame -> rescan raw frame),
            or ``None`` in the short form. The motion in the reference frame is
            ``transform @ rigid_transforms[k]``.
        nonrigid_ids: (M,) int64 ids listed as deformed.
        removed_ids: (L,) int64 ids listed as removed.
    """

    scan_id: str
    form: RescanForm
    transform: FloatArray | None
    rigid_ids: IntArray
    rigid_transforms: FloatArray | None
    nonrigid_ids: IntArray
    removed_ids: IntArray

    def validate(self, where: str) -> None:
        where = f"{where}, rescan {self.scan_id}"
        if self.form not in ("full", "short"):
            raise ValueError(f"{where}: field 'form' is {self.form!r}, expected 'full' or 'short'")
        if self.transform is not None:
            _check_shape(self.transform, (4, 4), where, "transform")
            if (problem := rigid_problem(self.transform)) is not None:
                raise ValueError(f"{where}: field 'transform' {problem}")
        k = int(self.rigid_ids.shape[0])
        if len(np.unique(self.rigid_ids)) != k:
            raise ValueError(f"{where}: field 'rigid_ids' lists an object twice")
        if self.rigid_transforms is not None:
            _check_shape(self.rigid_transforms, (k, 4, 4), where, "rigid_transforms")
            if (found := first_non_rigid(self.rigid_transforms)) is not None:
                row, problem = found
                raise ValueError(
                    f"{where}: rigid object {int(self.rigid_ids[row])}: transform {problem}"
                )

    def check_objects(self, reference_ids: np.ndarray, rescan_ids: np.ndarray, where: str) -> None:
        """The lists name objects of the reference, and removed ones are absent from the rescan.

        (A rigid object may be absent from the rescan: real 3RScan lists 13 objects as both
        moved and removed.)
        """
        where = f"{where}, rescan {self.scan_id}"
        # Python sets: these lists hold a few ids, where np.isin costs tens of microseconds
        reference = set(np.asarray(reference_ids).tolist())
        for name, ids in (
            ("rigid", self.rigid_ids),
            ("nonrigid", self.nonrigid_ids),
            ("removed", self.removed_ids),
        ):
            unknown = [i for i in ids.tolist() if i not in reference]
            if unknown:
                raise ValueError(
                    f"{where}: {name!r} lists object {unknown[0]}, which the reference scan "
                    "does not hold"
                )
        if len(self.removed_ids):
            gone = set(self.removed_ids.tolist())
            both = [i for i in self.nonrigid_ids.tolist() if i in gone]
            if both:  # deformed in the rescan and absent from it (real 3RScan: never)
                raise ValueError(
                    f"{where}: 'nonrigid' and 'removed' both list object {both[0]} (deformed "
                    "in the rescan and absent from it)"
                )
            rescan = set(np.asarray(rescan_ids).tolist())
            present = [i for i in self.removed_ids.tolist() if i in rescan]
            if present:
                raise ValueError(
                    f"{where}: 'removed' lists object {present[0]}, which is still present in "
                    "the rescan"
                )


@dataclass(frozen=True)
class Scene:
    """A reference scan with its rescans, their annotations, and the scene's split.

    ``rescans[i]`` is annotated by ``annotations[i]``. ``scene_id`` is the reference scan id.
    ``ambiguity`` holds the 3RScan ambiguity groups as tuples of (source, target) instance ids.
    """

    scene_id: str
    split: Split
    reference: Scan
    rescans: tuple[Scan, ...]
    annotations: tuple[RescanAnnotation, ...]
    ambiguity: tuple[tuple[tuple[int, int], ...], ...] = ()
    _scan_index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = {self.reference.scan_id: -1}
        index.update({s.scan_id: i for i, s in enumerate(self.rescans)})
        object.__setattr__(self, "_scan_index", index)

    @property
    def scans(self) -> tuple[Scan, ...]:
        """The reference followed by the rescans."""
        return (self.reference, *self.rescans)

    @property
    def scan_ids(self) -> tuple[str, ...]:
        return tuple(s.scan_id for s in self.scans)

    def has_scan(self, scan_id: str) -> bool:
        return scan_id in self._scan_index

    def scan(self, scan_id: str) -> Scan:
        return self.scans[self._index(scan_id) + 1]

    def annotation(self, scan_id: str) -> RescanAnnotation | None:
        """The annotation of a rescan, or ``None`` for the reference."""
        i = self._index(scan_id)
        return None if i < 0 else self.annotations[i]

    def to_reference(self, scan_id: str) -> FloatArray | None:
        """(4, 4) transform from ``scan_id``'s frame to the reference frame (``None``: unknown)."""
        i = self._index(scan_id)
        if i < 0:
            return np.eye(4)
        return self.annotations[i].transform

    def _index(self, scan_id: str) -> int:
        try:
            return self._scan_index[scan_id]
        except KeyError:
            raise ValueError(
                f"scene {self.scene_id}: no scan {scan_id!r}; it holds {list(self.scan_ids)}"
            ) from None

    def validate(
        self, num_attributes: int | None = None, num_predicates: int | None = None
    ) -> None:
        where = f"scene {self.scene_id}"
        if self.split not in SPLITS:
            raise ValueError(f"{where}: field 'split' is {self.split!r}, expected one of {SPLITS}")
        if self.reference.scan_id != self.scene_id:
            raise ValueError(f"{where}: reference scan id {self.reference.scan_id} differs")
        if len(self.rescans) != len(self.annotations):
            raise ValueError(
                f"{where}: {len(self.rescans)} rescans but {len(self.annotations)} annotations"
            )
        if len(self._scan_index) != 1 + len(self.rescans):
            raise ValueError(f"{where}: a scan id appears twice")
        for scan in self.scans:
            scan.validate(num_attributes, num_predicates)
        for scan, ann in zip(self.rescans, self.annotations, strict=True):
            if ann.scan_id != scan.scan_id:
                raise ValueError(
                    f"{where}: annotation {ann.scan_id} does not match rescan {scan.scan_id}"
                )
            ann.validate(where)
        self.validate_annotations()

    def validate_annotations(self) -> None:
        """Every rescan's lists name objects of the reference; removed ones are really gone."""
        where = f"scene {self.scene_id}"
        ref_ids = self.reference.objects.instance_ids
        for scan, ann in zip(self.rescans, self.annotations, strict=True):
            ann.check_objects(ref_ids, scan.objects.instance_ids, where)


@dataclass(frozen=True)
class Dataset:
    """All scenes of a 3RScan-format data set, with the taxonomy their class ids refer to."""

    scenes: tuple[Scene, ...]
    taxonomy_digest: str
    _scene_index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_scene_index", {s.scene_id: i for i, s in enumerate(self.scenes)})

    def __len__(self) -> int:
        return len(self.scenes)

    def __iter__(self) -> Iterator[Scene]:
        return iter(self.scenes)

    @property
    def num_scans(self) -> int:
        return sum(1 + len(s.rescans) for s in self.scenes)

    def split(self, name: Split) -> tuple[Scene, ...]:
        if name not in SPLITS:
            raise ValueError(f"unknown split {name!r}; expected one of {SPLITS}")
        return tuple(s for s in self.scenes if s.split == name)

    def scene(self, scene_id: str) -> Scene:
        try:
            return self.scenes[self._scene_index[scene_id]]
        except KeyError:
            raise ValueError(
                f"no scene {scene_id!r} in the data set ({len(self)} scenes)"
            ) from None

    def scene_of_scan(self, scan_id: str) -> Scene:
        """The scene that holds ``scan_id`` (reference or rescan)."""
        for s in self.scenes:
            if s.has_scan(scan_id):
                return s
        raise ValueError(f"no scan {scan_id!r} in the data set ({self.num_scans} scans)")


def apply_transform(transform: np.ndarray, points: np.ndarray) -> FloatArray:
    """Apply a (4, 4) homogeneous transform to (N, 3) points; returns (N, 3)."""
    pts = np.asarray(points, dtype=np.float64)
    return pts @ transform[:3, :3].T + transform[:3, 3]
