"""The ground truth of a synthetic set: the exact change probabilities of every pair.

Per reference -> rescan pair (:class:`PairTruth`): sorted reference ids ``(N,)`` and
probabilities ``(N, 3)`` in :data:`vsg_sim.data.labels.VARIABILITIES` order: state = ``s_i``
(0 for objects without a state; see ``has_state``), position = ``Q_i`` (given survival,
matching the label mask), instance = ``R_i`` (removed), plus the realised outcome ``(N, 3)``
and the rescan's transform (:mod:`vsg_sim.synth.change` defines the probabilities).
:class:`GeneratorTruth` is what ``synthetic_ground_truth.json`` holds; :func:`load_ground_truth`
reads it.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.formats import DatasetError, read_json
from vsg_sim.data.scene import BoolArray, FloatArray, IntArray, rigid_problem
from vsg_sim.synth.config import GROUND_TRUTH_FILE, SynthError


@dataclass(frozen=True)
class PairTruth:
    """Exact change probabilities of one reference -> rescan pair (``N`` reference objects).

    Attributes:
        reference_id, rescan_id: the pair.
        instance_ids: (N,) int64 sorted reference instance ids.
        probabilities: (N, 3) float64 in VARIABILITIES order (state, position, instance):
            state = P(state set changes | survives) for objects with a state, 0 otherwise;
            position = P(moved by more than epsilon | survives); instance = P(removed).
        has_state: (N,) bool, the object carries a state (in both scans when it survives).
        outcome: (N, 3) bool realised changes (state changed, moved, removed); state and
            position are False for removed objects.
        added_ids: (K,) int64 ids added in the rescan (not in the reference).
        transform: (4, 4) rescan -> reference transform (also for short-form test rescans).
    """

    reference_id: str
    rescan_id: str
    instance_ids: IntArray
    probabilities: FloatArray
    has_state: BoolArray
    outcome: BoolArray
    added_ids: IntArray
    transform: FloatArray

    def to_json(self) -> dict[str, Any]:
        def r6(a: np.ndarray) -> list[float]:
            return [round(float(v), 6) + 0.0 for v in a]

        return {
            "reference": self.reference_id,
            "rescan": self.rescan_id,
            "instance_ids": [int(i) for i in self.instance_ids],
            "p_state": r6(self.probabilities[:, 0]),
            "p_position": r6(self.probabilities[:, 1]),
            "p_instance": r6(self.probabilities[:, 2]),
            "has_state": [bool(b) for b in self.has_state],
            "state_changed": [bool(b) for b in self.outcome[:, 0]],
            "moved": [bool(b) for b in self.outcome[:, 1]],
            "removed": [bool(b) for b in self.outcome[:, 2]],
            "added": [int(i) for i in self.added_ids],
            "transform": r6(self.transform.flatten(order="F")),
        }

    @staticmethod
    def from_json(d: dict[str, Any]) -> PairTruth:
        n = len(d["instance_ids"])
        probs = np.stack(
            [
                np.asarray(d[k], dtype=np.float64).reshape(n)
                for k in ("p_state", "p_position", "p_instance")
            ],
            axis=1,
        )
        out = np.stack(
            [
                np.asarray(d[k], dtype=bool).reshape(n)
                for k in ("state_changed", "moved", "removed")
            ],
            axis=1,
        )
        return PairTruth(
            reference_id=str(d["reference"]),
            rescan_id=str(d["rescan"]),
            instance_ids=np.asarray(d["instance_ids"], dtype=np.int64).reshape(n),
            probabilities=probs,
            has_state=np.asarray(d["has_state"], dtype=bool).reshape(n),
            outcome=out,
            added_ids=np.asarray(d["added"], dtype=np.int64).reshape(-1),
            transform=_rigid(d["transform"], str(d["rescan"])),
        )


@dataclass(frozen=True)
class GeneratorTruth:
    """The exact change probabilities of every reference -> rescan pair of a synthetic set."""

    generator_version: int
    seed: int
    pairs: tuple[PairTruth, ...]
    _index: dict[tuple[str, str], int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = {(p.reference_id, p.rescan_id): k for k, p in enumerate(self.pairs)}
        object.__setattr__(self, "_index", index)

    def __len__(self) -> int:
        return len(self.pairs)

    def __iter__(self) -> Iterator[PairTruth]:
        return iter(self.pairs)

    def pair(self, reference_id: str, rescan_id: str) -> PairTruth:
        """The ground truth of one pair; raises ``KeyError`` naming it if unknown."""
        try:
            return self.pairs[self._index[(reference_id, rescan_id)]]
        except KeyError:
            raise KeyError(
                f"no ground truth for pair ({reference_id}, {rescan_id}); "
                f"{len(self.pairs)} pairs known"
            ) from None

    def to_json(self) -> dict[str, Any]:
        return {
            "generator_version": self.generator_version,
            "seed": self.seed,
            "variabilities": ["state", "position", "instance"],
            "conditioning": (
                "p_instance = P(removed); p_position = P(moved | survives); p_state = "
                "P(state changes | survives) for has_state objects, 0 otherwise"
            ),
            "pairs": [p.to_json() for p in self.pairs],
        }

    @staticmethod
    def from_json(doc: dict[str, Any]) -> GeneratorTruth:
        return GeneratorTruth(
            int(doc["generator_version"]),
            int(doc["seed"]),
            tuple(PairTruth.from_json(p) for p in doc["pairs"]),
        )


def _rigid(values: Any, rescan_id: str) -> FloatArray:
    """The sidecar's transform of a rescan: a rigid motion, as in ``3RScan.json``."""
    matrix = np.asarray(values, dtype=np.float64).reshape(4, 4, order="F")
    problem = rigid_problem(matrix)
    if problem is not None:  # the env places short-form test rescans with it
        raise ValueError(f"rescan {rescan_id}: transform {problem}")
    return matrix


def load_ground_truth(root: Path | str) -> GeneratorTruth:
    """Read ``synthetic_ground_truth.json`` of a synthetic data set root (through the data
    layer's safe JSON reader: regular file, bounded size and depth)."""
    path = Path(root) / GROUND_TRUTH_FILE
    if not os.path.lexists(path):
        raise SynthError(f"{path}: not found; is {root} a synthetic data set?")
    try:
        doc = read_json(path, root=os.path.realpath(root))  # a link out of the root is refused
    except DatasetError as exc:
        raise SynthError(str(exc)) from None
    try:
        return GeneratorTruth.from_json(doc)
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        detail = str(exc) if isinstance(exc, ValueError) else repr(exc)
        raise SynthError(f"{path}: malformed ground truth ({detail})") from None
