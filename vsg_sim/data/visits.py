"""Visit sequences: the rescans of a reference in the order the robot made them.

A long-term robot comes back to one place again and again. In a 3RScan-format data set the
visits of a place are the rescans of its reference; this module orders them and exposes each
place as a :class:`VisitSequence` (reference first, then the visits), with the visit times
where the data set records them.

Order: the order of the ``scans`` list of the reference's entry in ``3RScan.json``, which
the reader keeps (real 3RScan publishes no capture times; its list order is the only order
there is, so a sequence of real data is "the order 3RScan lists them in", a stated
assumption). A data set written by the multi-visit generator (``python -m vsg_sim.data
generate --visits T``) writes its rescans in visit order and their times, in days since the
reference, to :data:`VISITS_FILE` beside ``3RScan.json``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

from vsg_sim.data.formats import DatasetError, read_json
from vsg_sim.data.scene import Dataset, Scene, Split

#: The visit times of a multi-visit data set (optional; next to ``3RScan.json``).
VISITS_FILE = "visits.json"


@dataclass(frozen=True)
class VisitTimes:
    """Per scene, the times of its scans in days since the reference (reference first: 0)."""

    days: dict[str, tuple[float, ...]]

    def to_json(self) -> dict[str, object]:
        return {
            "unit": "days since the reference scan",
            "scenes": {k: [round(x, 4) for x in v] for k, v in sorted(self.days.items())},
        }


@dataclass(frozen=True)
class VisitSequence:
    """One place visited again and again: its reference and its visits, in order.

    Attributes:
        scene_id: the reference's scan id (the scene).
        split: the scene's split.
        scan_ids: (T + 1) scan ids, the reference first, then visits 1..T.
        days: (T + 1) days since the reference of each scan, or ``None`` where the data set
            records no times (real 3RScan).
    """

    scene_id: str
    split: Split
    scan_ids: tuple[str, ...]
    days: tuple[float, ...] | None

    @property
    def visits(self) -> int:
        """``T``: the number of visits after the reference."""
        return len(self.scan_ids) - 1

    def transition(self, visit: int) -> tuple[str, str]:
        """(previous scan, scan) of visit ``visit`` in 1..T: what changed since the robot was
        last there."""
        if not 1 <= visit <= self.visits:
            raise ValueError(
                f"scene {self.scene_id}: visit must be in 1..{self.visits}, got {visit!r}"
            )
        return self.scan_ids[visit - 1], self.scan_ids[visit]

    def transitions(self) -> list[tuple[str, str]]:
        """The ``T`` consecutive (previous scan, scan) pairs, in visit order."""
        return [self.transition(t) for t in range(1, self.visits + 1)]


def read_visit_times(root: Path | str) -> VisitTimes | None:
    """The visit times of the data set at ``root`` (``None`` if it has no :data:`VISITS_FILE`).

    Raises:
        DatasetError: the file is malformed (named, with the scene).
    """
    path = Path(root) / VISITS_FILE
    if not path.exists():
        return None
    doc = read_json(path, root=os.path.realpath(root))  # a link out of the root is refused
    scenes = doc.get("scenes") if isinstance(doc, dict) else None
    if not isinstance(scenes, dict):
        raise DatasetError(f"{path}: expected an object with a 'scenes' object")
    days: dict[str, tuple[float, ...]] = {}
    for scene_id, values in scenes.items():
        ok = isinstance(values, list) and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in values
        )
        if not ok or not values:
            raise DatasetError(f"{path}: scene {scene_id}: times must be a list of finite numbers")
        if values[0] != 0 or any(b < a for a, b in pairwise(values)):
            raise DatasetError(
                f"{path}: scene {scene_id}: times must start at 0 and never decrease"
            )
        days[str(scene_id)] = tuple(float(v) for v in values)
    return VisitTimes(days)


def visit_sequence(scene: Scene, times: VisitTimes | None = None) -> VisitSequence:
    """The visit sequence of one scene (its scans in data-set order)."""
    days = None
    if times is not None and scene.scene_id in times.days:
        days = times.days[scene.scene_id]
        if len(days) != len(scene.scan_ids):
            raise DatasetError(
                f"{VISITS_FILE}: scene {scene.scene_id}: {len(days)} times for "
                f"{len(scene.scan_ids)} scans"
            )
    return VisitSequence(scene.scene_id, scene.split, scene.scan_ids, days)


def visit_sequences(
    dataset: Dataset, times: VisitTimes | None = None, min_visits: int = 1
) -> tuple[VisitSequence, ...]:
    """The visit sequences of every scene with at least ``min_visits`` rescans."""
    return tuple(visit_sequence(s, times) for s in dataset if len(s.rescans) >= max(min_visits, 0))
