"""Perceived scene graphs: what a 3D scene-graph pipeline would report of a true scan.

The annotated 3RScan / 3DSSG graphs are ground truth; a robot's map comes out of a perception
pipeline (Hydra, Kimera, a 3DSSG-style network on its own segments) that misses objects,
confuses similar classes, places boxes with errors and gets relationships wrong.
:func:`perceive` turns a true :class:`~vsg_sim.data.scene.Scan` into such a perceived one:

* **missed objects**: an object is detected with a probability that grows with its size, the
  largest full box extent ``s``: :attr:`PerceptionConfig.detect_small` at or below
  :attr:`~PerceptionConfig.small_size`, :attr:`~PerceptionConfig.detect_large` at or above
  :attr:`~PerceptionConfig.large_size`, linear in ``log s`` between. A missed object is absent
  from the perceived scan; a detected one keeps its instance id (so that labels against the
  true rescans still line up). If every object is missed the largest one is kept (a scan
  holds at least one object).
* **class confusions**: a detected object whose class has partners in the confusion table
  (``assets/taxonomy/confusions.tsv``, :func:`read_confusions`) is relabelled with probability
  :attr:`~PerceptionConfig.confusion`, to a partner drawn in proportion to the table's weights.
  Nothing outside the table is ever confused.
* **box noise**: centroids get Gaussian noise of :attr:`~PerceptionConfig.centroid_sigma`
  metres per axis; extents are multiplied by ``exp(N(0, extent_sigma^2))`` per axis (relative
  noise, never negative). Rotations are kept.
* **relationships**: relations that name a missed object are dropped; every other one is
  missed with probability :attr:`~PerceptionConfig.relation_miss`; spurious ones are added, a
  Poisson number with mean :attr:`~PerceptionConfig.spurious_relations` times the true ones
  kept, each between two different detected objects drawn at random with a predicate drawn
  from the scan's own true predicates (a pipeline predicts the common ones), never an exact
  copy of a kept triple.

Attributes and states are passed through unchanged (attribute prediction is not modelled).
:func:`perceive_dataset` perceives every REFERENCE scan of a data set and keeps the rescans
true: a change is judged against the true world. Its annotations are restricted to the
detected objects, so the perceived data set validates. Labels derived from it by the
``centroid`` position rule see the centroid noise; score a perceived map against the TRUE
data set's labels of the detected objects, as ``benchmarks/perception_study.py`` does.

The three levels (:data:`PERCEPTION_LEVELS`) are ``"none"`` (the identity: the same scan),
``"realistic"`` and ``"poor"``; :class:`PerceptionConfig`'s docstring says where their
figures come from. Every draw comes from the explicit ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from vsg_sim.data.assets import asset_path
from vsg_sim.data.scene import (
    Dataset,
    IntArray,
    ObjectSet,
    Relationships,
    RescanAnnotation,
    Scan,
    Scene,
)
from vsg_sim.data.taxonomy import Taxonomy, TaxonomyError, default_taxonomy
from vsg_sim.suggestions import suggest

#: The confusion table's columns, in order.
CONFUSION_COLUMNS = ("class_a", "class_b", "weight", "basis")
#: Why a pair is in the table (the file's header explains each).
CONFUSION_BASES = ("nyu40", "rio27", "synonym", "shape")


@dataclass(frozen=True)
class PerceptionConfig:
    """The figures of one perception level (module docstring: what each one does).

    The named levels (:data:`PERCEPTION_LEVELS`) are order-of-magnitude choices made for this
    project from the ranges the literature reports; none is measured on this data, and the
    published figures are for other data sets, class sets and segmentations, so they bound
    the choices rather than fix them:

    * detection (``detect_small`` / ``detect_large``): Hydra (Hughes et al., RSS 2022) and
      Kimera (Rosinol et al., IJRR 2021) report that roughly half to four fifths of the
      annotated objects are found in their simulated and real scenes, with small objects
      missed most; 3D instance segmentation on ScanNet-style data reaches average precisions
      of about 0.4-0.7 at 50% overlap, far lower for small classes. ``realistic``: 0.6 of
      objects of 20 cm or less (cups, small items: about
      5% of the default set's test objects) and 0.95 of objects of 1.5 m or more (large
      furniture, walls, floors: about a third); ``poor``: 0.3 and 0.8.
    * class confusion (``confusion``): 3DSSG (Wald et al., CVPR 2020) and its successors
      (SGFN, Wu et al., CVPR 2021; SGGpoint, ...) report object top-1 accuracies of about
      0.5-0.7 over 3RScan's 160 classes with ground-truth segments, lower on predicted
      segments; most of the errors are between similar classes. Only such pairs are confused
      here, with probability 0.15 (``realistic``) or 0.35 (``poor``) for a class that has a
      partner.
    * box noise (``centroid_sigma`` m per axis, ``extent_sigma`` relative): object positions
      of Kimera / Hydra are reported with errors of a few centimetres to a few decimetres;
      0.05 m and 10% (``realistic``), 0.15 m and 25% (``poor``).
    * relationships (``relation_miss``, ``spurious_relations`` per kept true relation):
      3DSSG-style predicate prediction reports predicate recalls of roughly 0.4-0.9 depending
      on the predicate and on whether segments are true or predicted; 0.3 missed and 0.1
      spurious (``realistic``), 0.6 and 0.3 (``poor``).

    Attributes:
        name: the level's name (free text for a custom configuration).
        detect_small: detection probability of an object of ``small_size`` or less.
        detect_large: detection probability of an object of ``large_size`` or more.
        small_size: metres, largest full box extent of a "small" object.
        large_size: metres, largest full box extent of a "large" object.
        confusion: probability that a detected object with partners in the confusion table is
            relabelled to one of them.
        centroid_sigma: metres, standard deviation of the centroid noise per axis.
        extent_sigma: standard deviation of the log of the extent factor per axis.
        relation_miss: probability that a relation between two detected objects is missed.
        spurious_relations: mean number of spurious relations per kept true relation.
    """

    name: str
    detect_small: float = 1.0
    detect_large: float = 1.0
    small_size: float = 0.2
    large_size: float = 1.5
    confusion: float = 0.0
    centroid_sigma: float = 0.0
    extent_sigma: float = 0.0
    relation_miss: float = 0.0
    spurious_relations: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"PerceptionConfig.{f.name} must be a finite number, got {v!r}")
        for name in ("detect_small", "detect_large", "confusion", "relation_miss"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(
                    f"PerceptionConfig.{name} must lie in [0, 1], got {getattr(self, name)!r}"
                )
        for name in ("centroid_sigma", "extent_sigma", "spurious_relations"):
            if getattr(self, name) < 0:
                raise ValueError(
                    f"PerceptionConfig.{name} must be >= 0, got {getattr(self, name)!r}"
                )
        if not 0 < self.small_size < self.large_size:
            raise ValueError(
                "PerceptionConfig needs 0 < small_size < large_size, got "
                f"{self.small_size!r} and {self.large_size!r}"
            )

    @property
    def is_identity(self) -> bool:
        """Every object detected, nothing confused, no noise, relations exact."""
        return (
            self.detect_small == self.detect_large == 1.0
            and self.confusion == self.centroid_sigma == self.extent_sigma == 0.0
            and self.relation_miss == self.spurious_relations == 0.0
        )

    def detection_probability(self, extents: np.ndarray) -> np.ndarray:
        """(N,) detection probability of boxes with FULL ``extents`` (N, 3), metres."""
        size = np.maximum(np.asarray(extents, dtype=np.float64).reshape(-1, 3).max(axis=1), 1e-9)
        t = np.log(size / self.small_size) / math.log(self.large_size / self.small_size)
        t = np.clip(t, 0.0, 1.0)
        return np.asarray(self.detect_small + (self.detect_large - self.detect_small) * t)


#: The identity: the perceived scan is the true one.
NONE = PerceptionConfig("none")
#: A current pipeline on a well-scanned room (figures: :class:`PerceptionConfig`).
REALISTIC = PerceptionConfig(
    "realistic",
    detect_small=0.6,
    detect_large=0.95,
    confusion=0.15,
    centroid_sigma=0.05,
    extent_sigma=0.10,
    relation_miss=0.3,
    spurious_relations=0.1,
)
#: A weak pipeline or a poorly scanned room.
POOR = PerceptionConfig(
    "poor",
    detect_small=0.3,
    detect_large=0.8,
    confusion=0.35,
    centroid_sigma=0.15,
    extent_sigma=0.25,
    relation_miss=0.6,
    spurious_relations=0.3,
)
#: The named levels.
PERCEPTION_LEVELS: dict[str, PerceptionConfig] = {c.name: c for c in (NONE, REALISTIC, POOR)}


def perception_config(level: str | PerceptionConfig, argument: str = "level") -> PerceptionConfig:
    """A named level's :class:`PerceptionConfig` (a config is returned as it is).

    Raises:
        ValueError: ``level`` is not a known name; the message names ``argument``.
    """
    if isinstance(level, PerceptionConfig):
        return level
    if isinstance(level, str) and level in PERCEPTION_LEVELS:
        return PERCEPTION_LEVELS[level]
    known = ", ".join(PERCEPTION_LEVELS)
    hint = suggest(str(level), PERCEPTION_LEVELS, "perception level", list_known=True)
    raise ValueError(
        f"argument {argument!r}: {hint} (expected one of {known} or a PerceptionConfig)"
    )


@dataclass(frozen=True)
class ConfusionTable:
    """Which classes a pipeline confuses: for every class id, its partners and their weights.

    Attributes:
        pairs: the table's unordered pairs of class labels, in file order, with their weight.
        partners: class id -> (partner class ids, probabilities summing to 1).
    """

    pairs: tuple[tuple[str, str, float], ...]
    partners: dict[int, tuple[IntArray, np.ndarray]]

    def allowed(self) -> frozenset[tuple[str, str]]:
        """Every (true label, perceived label) the table allows, both directions."""
        return frozenset((a, b) for a, b, _ in self.pairs) | frozenset(
            (b, a) for a, b, _ in self.pairs
        )


def _confusion_rows(path: Path) -> Iterable[tuple[int, list[str]]]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise TaxonomyError(f"{path}: cannot read the confusion table ({exc})") from exc
    lines = [(i, ln) for i, ln in enumerate(text.splitlines(), start=1) if ln.strip()]
    lines = [(i, ln) for i, ln in lines if not ln.startswith("#")]
    if not lines or lines[0][1].split("\t") != list(CONFUSION_COLUMNS):
        raise TaxonomyError(
            f"{path}: the confusion table's first row must be the header "
            f"{'<TAB>'.join(CONFUSION_COLUMNS)!r}"
        )
    if len(lines) == 1:
        raise TaxonomyError(f"{path}: the confusion table holds no rows")
    for i, ln in lines[1:]:
        yield i, ln.split("\t")


def read_confusions(path: Path | None = None, taxonomy: Taxonomy | None = None) -> ConfusionTable:
    """Read a confusion table (default: ``assets/taxonomy/confusions.tsv``).

    Raises:
        TaxonomyError: (a ``ValueError``) naming the file and line: a missing header, a row
            without four tab-separated fields, a class not in ``taxonomy`` (default: the
            project's), a class paired with itself, a pair listed twice, a weight that is not
            a positive number, a basis not in :data:`CONFUSION_BASES`.
    """
    path = Path(path) if path is not None else asset_path("taxonomy", "confusions.tsv")
    taxonomy = taxonomy or default_taxonomy()
    pairs: list[tuple[str, str, float]] = []
    seen: set[frozenset[str]] = set()
    for line, cells in _confusion_rows(path):
        where = f"{path}: line {line}"
        if len(cells) != len(CONFUSION_COLUMNS):
            raise TaxonomyError(
                f"{where}: expected {len(CONFUSION_COLUMNS)} tab-separated fields "
                f"({', '.join(CONFUSION_COLUMNS)}), got {len(cells)}"
            )
        a, b, weight_text, basis = (c.strip() for c in cells)
        for label in (a, b):
            if not taxonomy.has_class(label):
                raise TaxonomyError(f"{where}: {suggest(label, taxonomy.labels, 'class label')}")
        if a == b:
            raise TaxonomyError(f"{where}: class {a!r} is paired with itself")
        if frozenset((a, b)) in seen:
            raise TaxonomyError(f"{where}: the pair {a!r} / {b!r} is listed twice")
        try:
            weight = float(weight_text)
        except ValueError:
            weight = math.nan
        if not (math.isfinite(weight) and weight > 0):
            raise TaxonomyError(f"{where}: weight must be a positive number, got {weight_text!r}")
        if basis not in CONFUSION_BASES:
            raise TaxonomyError(f"{where}: basis must be one of {CONFUSION_BASES}, got {basis!r}")
        seen.add(frozenset((a, b)))
        pairs.append((a, b, weight))
    weights: dict[int, dict[int, float]] = {}
    for a, b, w in pairs:
        ia, ib = taxonomy.class_id(a), taxonomy.class_id(b)
        weights.setdefault(ia, {})[ib] = w
        weights.setdefault(ib, {})[ia] = w
    partners = {
        c: (
            np.array(sorted(ws), dtype=np.int64),
            np.array([ws[k] for k in sorted(ws)]) / sum(ws.values()),
        )
        for c, ws in weights.items()
    }
    return ConfusionTable(tuple(pairs), partners)


def _confuse(
    class_ids: IntArray, rate: float, table: ConfusionTable, rng: np.random.Generator
) -> IntArray:
    """Class ids after confusions (one uniform draw per object, one more per confusion)."""
    out = class_ids.copy()
    u = rng.random(len(class_ids))
    for k, c in enumerate(class_ids.tolist()):
        if c in table.partners and u[k] < rate:
            ids, p = table.partners[c]
            out[k] = ids[int(rng.choice(len(ids), p=p))]
    return out


def _perceive_objects(
    objects: ObjectSet,
    config: PerceptionConfig,
    rng: np.random.Generator,
    taxonomy: Taxonomy,
    table: ConfusionTable,
) -> ObjectSet:
    n = len(objects)
    detected = rng.random(n) < config.detection_probability(objects.extents)
    if not detected.any():
        detected[int(np.argmax(objects.extents.max(axis=1)))] = True
    kept = objects.take(np.flatnonzero(detected))
    m = len(kept)
    class_ids = _confuse(kept.class_ids, config.confusion, table, rng)
    centroids = kept.centroids + rng.normal(0.0, config.centroid_sigma, (m, 3))
    extents = kept.extents * np.exp(rng.normal(0.0, config.extent_sigma, (m, 3)))
    return replace(
        kept,
        class_ids=class_ids,
        labels=tuple(taxonomy.classes[int(c)].label for c in class_ids),
        centroids=centroids,
        extents=extents,
    )


def _perceive_relations(
    rel: Relationships, ids: IntArray, config: PerceptionConfig, rng: np.random.Generator
) -> Relationships:
    both = np.isin(rel.subjects, ids) & np.isin(rel.objects, ids)
    keep = both & (rng.random(len(rel)) >= config.relation_miss)
    subjects, objects, predicates = rel.subjects[keep], rel.objects[keep], rel.predicates[keep]
    num = int(rng.poisson(config.spurious_relations * int(keep.sum())))
    if num == 0 or len(ids) < 2 or not len(rel):
        return Relationships(subjects, objects, predicates)
    pool = rel.predicates[rel.predicates > 0]
    pool = pool if len(pool) else rel.predicates
    s = rng.integers(0, len(ids), num)
    o = (s + rng.integers(1, len(ids), num)) % len(ids)  # a different object
    p = pool[rng.integers(0, len(pool), num)]
    existing = set(zip(subjects.tolist(), objects.tolist(), predicates.tolist(), strict=True))
    new = []
    for triple in zip(ids[s].tolist(), ids[o].tolist(), p.tolist(), strict=True):
        if triple not in existing:
            existing.add(triple)
            new.append(triple)
    if not new:
        return Relationships(subjects, objects, predicates)
    add = np.array(new, dtype=np.int64).reshape(-1, 3)
    return Relationships(
        np.concatenate([subjects, add[:, 0]]),
        np.concatenate([objects, add[:, 1]]),
        np.concatenate([predicates, add[:, 2]]),
    )


def perceive(
    scan: Scan,
    level: str | PerceptionConfig,
    rng: np.random.Generator,
    taxonomy: Taxonomy | None = None,
    confusions: ConfusionTable | None = None,
) -> Scan:
    """The scene graph a perception pipeline of ``level`` reports of the true ``scan``.

    Args:
        level: a name of :data:`PERCEPTION_LEVELS` or a :class:`PerceptionConfig`.
        rng: every draw comes from it.
        taxonomy: the taxonomy of ``scan``'s class ids (default: the project's).
        confusions: the confusion table (default: :func:`read_confusions` of the shipped one
            against ``taxonomy``).

    Returns:
        The perceived scan (same id; detected objects keep their instance ids). Level
        ``"none"`` returns ``scan`` itself and draws nothing.

    Raises:
        ValueError: an unknown level name (naming the argument ``level``).
    """
    config = perception_config(level)
    if config.is_identity:
        return scan
    taxonomy = taxonomy or default_taxonomy()
    table = confusions if confusions is not None else read_confusions(taxonomy=taxonomy)
    objects = _perceive_objects(scan.objects, config, rng, taxonomy, table)
    rel = _perceive_relations(scan.relationships, objects.instance_ids, config, rng)
    return Scan(scan.scan_id, objects, rel)


def _restrict(ann: RescanAnnotation, ids: IntArray) -> RescanAnnotation:
    """An annotation's lists restricted to the objects ``ids`` of the perceived reference."""
    rigid = np.isin(ann.rigid_ids, ids)
    return replace(
        ann,
        rigid_ids=ann.rigid_ids[rigid],
        rigid_transforms=None if ann.rigid_transforms is None else ann.rigid_transforms[rigid],
        nonrigid_ids=ann.nonrigid_ids[np.isin(ann.nonrigid_ids, ids)],
        removed_ids=ann.removed_ids[np.isin(ann.removed_ids, ids)],
    )


def perceive_scene(
    scene: Scene,
    level: str | PerceptionConfig,
    rng: np.random.Generator,
    taxonomy: Taxonomy | None = None,
    confusions: ConfusionTable | None = None,
) -> Scene:
    """``scene`` with its reference perceived (:func:`perceive`) and its rescans true.

    The annotations and ambiguity groups keep only what names detected objects."""
    reference = perceive(scene.reference, level, rng, taxonomy, confusions)
    if reference is scene.reference:
        return scene
    ids = reference.objects.instance_ids
    known = set(ids.tolist())
    ambiguity = tuple(
        g for g in (tuple(p for p in group if p[0] in known) for group in scene.ambiguity) if g
    )
    return replace(
        scene,
        reference=reference,
        annotations=tuple(_restrict(a, ids) for a in scene.annotations),
        ambiguity=ambiguity,
    )


def scene_seed(seed: int, scene_id: str) -> np.random.SeedSequence:
    """The seed of one scene's perception: a scene's draws do not depend on the others."""
    return np.random.SeedSequence([seed, zlib.crc32(scene_id.encode("utf-8"))])


def perceive_dataset(
    dataset: Dataset,
    level: str | PerceptionConfig,
    seed: int,
    taxonomy: Taxonomy | None = None,
    confusions: ConfusionTable | None = None,
) -> Dataset:
    """Every scene of ``dataset`` with its reference scan perceived and its rescans true.

    Each scene draws from its own generator (:func:`scene_seed` of ``seed`` and its id), so a
    scene is perceived the same in any subset of the data set.
    """
    config = perception_config(level)
    if config.is_identity:
        return dataset
    taxonomy = taxonomy or default_taxonomy()
    table = confusions if confusions is not None else read_confusions(taxonomy=taxonomy)
    scenes = tuple(
        perceive_scene(
            s, config, np.random.default_rng(scene_seed(seed, s.scene_id)), taxonomy, table
        )
        for s in dataset.scenes
    )
    return Dataset(scenes, dataset.taxonomy_digest)
