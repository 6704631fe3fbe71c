"""Object classes, attributes and relationship predicates of 3RScan / 3DSSG scene graphs.

The project ships its own taxonomy in ``assets/taxonomy/`` (``classes.tsv``, ``attributes.tsv``,
``relationships.tsv``; found through :mod:`vsg_sim.data.assets`, also in an installed wheel). A user who downloaded the real 3DSSG metadata can build a taxonomy from
``classes.txt`` / ``attributes.txt`` / ``relationships.txt`` and the RIO mapping CSV instead with
:func:`read_3dssg_taxonomy`; both give the same :class:`Taxonomy` type.

Class groupings (``nyu40``, ``eigen13``, ``rio27``) are stored as ``"id:name"`` strings of the
coarser taxonomy, so a class can be re-labelled for the taxonomy ablation with
:meth:`Taxonomy.group_ids`.
"""

from __future__ import annotations

import csv
import hashlib
import io
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Literal

from vsg_sim.data.assets import ASSETS_DIR, asset_path
from vsg_sim.data.fileio import read_regular_file
from vsg_sim.suggestions import suggest

TAXONOMY_DIR = ASSETS_DIR / "taxonomy"

GroupLevel = Literal["full", "nyu40", "eigen13", "rio27"]
GROUP_LEVELS: tuple[GroupLevel, ...] = ("full", "nyu40", "eigen13", "rio27")

#: The 9 attribute categories of 3DSSG, in file order.
ATTRIBUTE_CATEGORIES = (
    "color",
    "shape",
    "style",
    "state",
    "size",
    "material",
    "texture",
    "other",
    "symmetry",
)


class TaxonomyError(ValueError):
    """A taxonomy file is malformed or a name is not part of the taxonomy."""


@dataclass(frozen=True)
class ObjectClass:
    """One object class of the taxonomy.

    ``rio527_id`` is the 3RScan v2 ``global_id`` (1-528) used in ``objects.json``; ``nyu40``,
    ``eigen13`` and ``rio27`` are ``"id:name"`` group strings; ``states`` the 3DSSG states the
    class can take (empty for classes without a state).
    """

    label: str
    rio527_id: int
    nyu40: str
    eigen13: str
    rio27: str
    structural: bool
    movable: bool
    states: tuple[str, ...]


@dataclass(frozen=True)
class Taxonomy:
    """Classes, attributes and relationship predicates, in a fixed order.

    Class index ``i`` (the ``class_ids`` of :class:`vsg_sim.data.scene.ObjectSet`) is the row of
    ``classes``; attribute index ``j`` the column of the attribute multi-hot; predicate index
    ``k`` the 3DSSG ``rel_index``.
    """

    classes: tuple[ObjectClass, ...]
    attributes: tuple[tuple[str, str], ...]
    relationships: tuple[str, ...]
    _class_index: dict[str, int] = field(init=False, repr=False, compare=False)
    _attribute_index: dict[tuple[str, str], int] = field(init=False, repr=False, compare=False)
    _relationship_index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        labels = [c.label for c in self.classes]
        if len(set(labels)) != len(labels):
            dup = sorted({x for x in labels if labels.count(x) > 1})
            raise TaxonomyError(f"duplicate class labels in taxonomy: {dup}")
        if len(set(self.attributes)) != len(self.attributes):
            raise TaxonomyError("duplicate attributes in taxonomy")
        for cat, _ in self.attributes:
            if cat not in ATTRIBUTE_CATEGORIES:
                raise TaxonomyError(
                    f"attribute category {cat!r} is not one of {ATTRIBUTE_CATEGORIES}"
                )
        state_values = {v for c, v in self.attributes if c == "state"}
        for c in self.classes:
            bad = [s for s in c.states if s not in state_values]
            if bad:
                raise TaxonomyError(f"class {c.label!r} lists unknown states {bad}")
        object.__setattr__(self, "_class_index", {lab: i for i, lab in enumerate(labels)})
        object.__setattr__(self, "_attribute_index", {a: i for i, a in enumerate(self.attributes)})
        object.__setattr__(
            self, "_relationship_index", {r: i for i, r in enumerate(self.relationships)}
        )

    # -- look-ups -------------------------------------------------------------------------------
    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(c.label for c in self.classes)

    @property
    def num_classes(self) -> int:
        return len(self.classes)

    @property
    def num_attributes(self) -> int:
        return len(self.attributes)

    @property
    def num_relationships(self) -> int:
        return len(self.relationships)

    @property
    def state_values(self) -> tuple[str, ...]:
        """The values of the ``state`` attribute category, in attribute order."""
        return tuple(v for c, v in self.attributes if c == "state")

    def has_class(self, label: str) -> bool:
        return label in self._class_index

    def class_id(self, label: str) -> int:
        """Index of class ``label``; raises :class:`TaxonomyError` with suggestions if unknown."""
        try:
            return self._class_index[label]
        except KeyError:
            raise TaxonomyError(suggest(label, self.labels, "class label")) from None

    def attribute_id(self, category: str, value: str) -> int:
        try:
            return self._attribute_index[(category, value)]
        except KeyError:
            known = [f"{c}:{v}" for c, v in self.attributes]
            raise TaxonomyError(suggest(f"{category}:{value}", known, "attribute")) from None

    def relationship_id(self, name: str) -> int:
        try:
            return self._relationship_index[name]
        except KeyError:
            raise TaxonomyError(
                suggest(name, self.relationships, "relationship predicate")
            ) from None

    def group_names(self, level: GroupLevel) -> tuple[str, ...]:
        """Sorted ``"id:name"`` groups of a coarser taxonomy (or the labels for ``"full"``)."""
        if level == "full":
            return self.labels
        if level not in GROUP_LEVELS:
            raise TaxonomyError(suggest(str(level), list(GROUP_LEVELS), "taxonomy level"))
        groups = {getattr(c, level) for c in self.classes}
        return tuple(sorted(groups, key=lambda g: (int(g.split(":", 1)[0]), g)))

    def group_ids(self, level: GroupLevel) -> tuple[int, ...]:
        """For every class index, the index of its group in :meth:`group_names` of ``level``."""
        if level == "full":
            return tuple(range(self.num_classes))
        names = self.group_names(level)
        index = {g: i for i, g in enumerate(names)}
        return tuple(index[getattr(c, level)] for c in self.classes)

    def digest(self) -> str:
        """A stable SHA-256 of the taxonomy's content (checkpoints store it)."""
        h = hashlib.sha256()
        for c in self.classes:
            h.update(repr(c).encode())
        h.update(repr(self.attributes).encode())
        h.update(repr(self.relationships).encode())
        return h.hexdigest()


# ---------------------------------------------------------------------------------------------
# Readers
# ---------------------------------------------------------------------------------------------
def _read_tsv(path: Path) -> list[dict[str, str]]:
    try:
        lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln and ln[0] != "#"]
    except OSError as exc:
        raise TaxonomyError(f"{path}: cannot read taxonomy file ({exc.strerror})") from exc
    rows = list(csv.DictReader(lines, delimiter="\t"))
    if not rows:
        raise TaxonomyError(f"{path}: taxonomy file holds no rows")
    return rows


def _parse_bool(text: str, path: Path, row: int, column: str) -> bool:
    if text not in ("0", "1"):
        raise TaxonomyError(f"{path}: row {row}, column {column!r} must be 0 or 1, got {text!r}")
    return text == "1"


def read_taxonomy(directory: Path) -> Taxonomy:
    """Read a taxonomy folder in the project's format (``classes.tsv`` etc.)."""
    directory = Path(directory)
    classes = []
    path = directory / "classes.tsv"
    for i, row in enumerate(_read_tsv(path), start=1):
        try:
            classes.append(
                ObjectClass(
                    label=row["label"],
                    rio527_id=int(row["rio527_id"]),
                    nyu40=row["nyu40"],
                    eigen13=row["eigen13"],
                    rio27=row["rio27"],
                    structural=_parse_bool(row["structural"], path, i, "structural"),
                    movable=_parse_bool(row["movable"], path, i, "movable"),
                    states=tuple(s for s in (row["states"] or "").split("|") if s),
                )
            )
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, TaxonomyError):
                raise
            raise TaxonomyError(f"{path}: row {i} is malformed ({exc!r})") from exc
    apath = directory / "attributes.tsv"
    attributes = tuple((r["category"], r["value"]) for r in _read_tsv(apath))
    rpath = directory / "relationships.tsv"
    relationships = tuple(r["name"] for r in _read_tsv(rpath))
    return Taxonomy(tuple(classes), attributes, relationships)


@cache
def default_taxonomy() -> Taxonomy:
    """The project's taxonomy shipped in ``assets/taxonomy`` (cached)."""
    return read_taxonomy(asset_path("taxonomy"))


#: Size limit of one 3DSSG taxonomy file (the real ones are under 100 kB).
MAX_TAXONOMY_FILE_BYTES = 64 * 2**20


def _read_user_text(path: Path) -> str:
    """A downloaded taxonomy file as text: regular files only (no FIFO hang), bounded size."""
    data = read_regular_file(Path(path), MAX_TAXONOMY_FILE_BYTES, TaxonomyError)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TaxonomyError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def _read_lines(path: Path) -> list[str]:
    return [ln.strip() for ln in _read_user_text(path).splitlines() if ln.strip()]


def read_3dssg_attributes(path: Path) -> tuple[tuple[str, str], ...]:
    """Parse 3DSSG ``attributes.txt`` (``category:value`` per line)."""
    out = []
    for i, line in enumerate(_read_lines(path), start=1):
        if ":" not in line:
            raise TaxonomyError(f"{path}: line {i} is not 'category:value': {line!r}")
        cat, value = line.split(":", 1)
        out.append((cat.strip(), value.strip()))
    return tuple(out)


def read_3dssg_relationships(path: Path) -> tuple[str, ...]:
    """Parse 3DSSG ``relationships.txt`` (one predicate per line, line index = rel_index)."""
    return tuple(_read_lines(path))


def read_3dssg_classes(path: Path) -> dict[int, str]:
    """Parse 3DSSG ``classes.txt`` (``global_id<TAB>label<TAB>gloss...``) to ``{id: label}``."""
    out: dict[int, str] = {}
    for i, line in enumerate(_read_lines(path), start=1):
        parts = line.split("\t")
        try:
            out[int(parts[0])] = parts[1].strip()
        except (IndexError, ValueError):
            raise TaxonomyError(
                f"{path}: line {i} is not 'id<TAB>label...': {line[:60]!r}"
            ) from None
    return out


def read_rio_mapping(path: Path) -> dict[str, tuple[int, str, str, str]]:
    """Parse ``3RScan.v2_semantic_classes_mapping.csv`` to ``{label: (id, nyu40, eigen13, rio27)}``.

    Row 1 is a note and row 2 the header; each blank header column holds the id of the next
    named column, so groups are returned as ``"id:name"`` strings.
    """
    rows = list(csv.reader(io.StringIO(_read_user_text(path), newline="")))
    header_row = next((i for i, r in enumerate(rows) if r and r[0].strip() == "Global ID"), None)
    if header_row is None:
        raise TaxonomyError(f"{path}: no 'Global ID' header row; is this the RIO mapping CSV?")
    out = {}
    for i, r in enumerate(rows[header_row + 1 :], start=header_row + 2):
        if not r or not r[0].strip():
            continue
        try:
            out[r[1]] = (
                int(r[0]),
                f"{int(r[2])}:{r[3]}",
                f"{int(r[4])}:{r[5]}",
                f"{int(r[6])}:{r[7]}",
            )
        except (IndexError, ValueError):
            raise TaxonomyError(f"{path}: row {i} is malformed: {r[:8]}") from None
    return out


def read_3dssg_taxonomy(
    classes_txt: Path,
    relationships_txt: Path,
    attributes_txt: Path,
    mapping_csv: Path,
    base: Taxonomy | None = None,
) -> Taxonomy:
    """Build a taxonomy from a real 3DSSG download (all 528 classes).

    ``structural``/``movable``/``states`` are not in those files; they are taken from ``base``
    (default: the project's taxonomy) where it knows the label, else the class is treated as a
    movable, stateless object.
    """
    base = base or default_taxonomy()
    ids = read_3dssg_classes(classes_txt)
    mapping = read_rio_mapping(mapping_csv)
    attributes = read_3dssg_attributes(attributes_txt)
    state_values = {v for c, v in attributes if c == "state"}
    classes = []
    for gid, label in sorted(ids.items()):
        if label not in mapping:
            raise TaxonomyError(
                f"{mapping_csv}: class {label!r} (id {gid}) of {classes_txt} missing"
            )
        _, nyu, eig, rio = mapping[label]
        known = base.classes[base.class_id(label)] if base.has_class(label) else None
        classes.append(
            ObjectClass(
                label=label,
                rio527_id=gid,
                nyu40=nyu,
                eigen13=eig,
                rio27=rio,
                structural=known.structural if known else False,
                movable=known.movable if known else True,
                states=tuple(s for s in known.states if s in state_values) if known else (),
            )
        )
    return Taxonomy(tuple(classes), attributes, read_3dssg_relationships(relationships_txt))
