"""Cross-rescan persistence: is an object that moved in one rescan moved in another?

For every reference with two or more rescans, every non-structural object of the reference
(:data:`STRUCTURAL_LABELS` excluded) and every ORDERED pair (A, B) of distinct rescans, the
object is *moved in X* when rescan X's ``rigid`` list holds it (both rescans are compared with
the reference; a removed object counts as not moved). The statistic is the pair

    P(moved in B | moved in A)   and   P(moved in B | not moved in A),

with percentile intervals from a bootstrap over references (the independent unit). On the
public 3RScan metadata (3RScan.json and the 3DSSG validation subset's objects) it is 0.555
and 0.055 over 9,138 triples of 30 references; a generator whose rescans are independent draws
from the reference gives less persistence than that, a chained one (:mod:`vsg_sim.synth.visits`)
is calibrated to it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from itertools import permutations
from typing import Any

import numpy as np

from vsg_sim.data.scene import BoolArray, Dataset, IntArray

#: Classes left out of the statistic (structure and openings).
STRUCTURAL_LABELS = frozenset(
    {"floor", "wall", "ceiling", "door", "window", "doorframe", "windowsill", "pillar", "column"}
)


@dataclass(frozen=True)
class PersistenceTriples:
    """``K`` (object, rescan A, rescan B) triples.

    Attributes:
        scene: (K,) int64 index into ``scene_ids`` of the triple's reference.
        moved_a, moved_b: (K,) bool, the object is moved in rescan A / B.
        scene_ids: the references.
    """

    scene: IntArray
    moved_a: BoolArray
    moved_b: BoolArray
    scene_ids: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.scene.shape[0])


@dataclass(frozen=True)
class Persistence:
    """The statistic with its scene-bootstrap 95% percentile intervals."""

    given_moved: float
    given_moved_interval: tuple[float, float]
    given_still: float
    given_still_interval: tuple[float, float]
    triples: int
    scenes: int

    @property
    def lift(self) -> float:
        return self.given_moved / self.given_still if self.given_still > 0 else float("inf")

    def to_json(self) -> dict[str, object]:
        return {
            "p_moved_given_moved": round(self.given_moved, 4),
            "p_moved_given_moved_ci95": [round(x, 4) for x in self.given_moved_interval],
            "p_moved_given_still": round(self.given_still, 4),
            "p_moved_given_still_ci95": [round(x, 4) for x in self.given_still_interval],
            "lift": round(self.lift, 2),
            "triples": self.triples,
            "scenes": self.scenes,
            "interval": "percentile bootstrap over references",
        }


def triples_from_rescans(
    references: Iterable[tuple[str, Iterable[int], list[set[int]]]],
) -> PersistenceTriples:
    """Triples from (reference id, its non-structural object ids, per rescan the set of moved
    ids) records; references with fewer than two rescans are skipped."""
    scene: list[int] = []
    a_l: list[bool] = []
    b_l: list[bool] = []
    ids: list[str] = []
    for ref_id, objects, moved in references:
        if len(moved) < 2:
            continue
        k = len(ids)
        ids.append(ref_id)
        objs = sorted(objects)
        for a, b in permutations(range(len(moved)), 2):
            for i in objs:
                scene.append(k)
                a_l.append(i in moved[a])
                b_l.append(i in moved[b])
    return PersistenceTriples(
        np.array(scene, dtype=np.int64),
        np.array(a_l, dtype=bool),
        np.array(b_l, dtype=bool),
        tuple(ids),
    )


def dataset_triples(dataset: Dataset) -> PersistenceTriples:
    """Triples of a data set read by :mod:`vsg_sim.data.reader` (its rescans' ``rigid`` lists)."""
    records = []
    for scene in dataset:
        objs = scene.reference.objects
        keep = [
            int(i) for i, lab in zip(objs.instance_ids, objs.labels, strict=True)
            if lab not in STRUCTURAL_LABELS
        ]  # fmt: skip
        moved = [set(np.asarray(a.rigid_ids).tolist()) for a in scene.annotations]
        records.append((scene.scene_id, keep, moved))
    return triples_from_rescans(records)


def metadata_triples(
    scenes_index: Iterable[Mapping[str, Any]], objects_by_scan: Mapping[str, Mapping[int, str]]
) -> PersistenceTriples:
    """Triples from the entries of :func:`~vsg_sim.data.read_scenes_index` (3RScan.json) and
    the labelled objects of the references (scan id -> instance id -> label, e.g. the 3DSSG
    subset's); references without labelled objects are skipped."""
    records = []
    for entry in scenes_index:
        ref = str(entry["reference"])
        if ref not in objects_by_scan:
            continue
        keep = [i for i, lab in objects_by_scan[ref].items() if lab not in STRUCTURAL_LABELS]
        moved = [set(np.asarray(a.rigid_ids).tolist()) for a in entry["rescans"]]
        records.append((ref, keep, moved))
    return triples_from_rescans(records)


def persistence(
    triples: PersistenceTriples, rng: np.random.Generator, resamples: int = 2000
) -> Persistence:
    """The statistic and its intervals (bootstrap over references, percentile).

    Raises:
        ValueError: no triple, or none with the object moved in A.
    """
    if len(triples) == 0 or not triples.moved_a.any():
        raise ValueError("persistence needs triples with objects moved in rescan A")
    n = len(triples.scene_ids)
    counts = np.zeros((n, 4))  # per scene: moved A, moved A & B, still A, still A & moved B
    np.add.at(counts[:, 0], triples.scene, triples.moved_a)
    np.add.at(counts[:, 1], triples.scene, triples.moved_a & triples.moved_b)
    np.add.at(counts[:, 2], triples.scene, ~triples.moved_a)
    np.add.at(counts[:, 3], triples.scene, ~triples.moved_a & triples.moved_b)

    def ratios(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        with np.errstate(invalid="ignore", divide="ignore"):
            return c[..., 1] / c[..., 0], c[..., 3] / c[..., 2]

    moved, still = ratios(counts.sum(axis=0))
    draws = rng.integers(0, n, size=(resamples, n))
    boot_m, boot_s = ratios(counts[draws].sum(axis=1))

    def interval(x: np.ndarray) -> tuple[float, float]:
        x = x[np.isfinite(x)]
        return float(np.quantile(x, 0.025)), float(np.quantile(x, 0.975))

    return Persistence(
        float(moved),
        interval(boot_m),
        float(still),
        interval(boot_s),
        len(triples),
        n,
    )
