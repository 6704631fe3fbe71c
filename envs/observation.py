"""The observation of ``VSGChangeDetection-v0``: its spaces and how they are built.

Two variants (``EnvConfig.observation``), both padded to ``M = max_objects`` rows (object ``i``
is the ``i``-th inspectable prior object; rows past the episode's ``N`` objects are 0):

``"dict"`` (default), a ``Dict``:

| key               | space / shape              | meaning                                         |
|-------------------|----------------------------|-------------------------------------------------|
| centroids         | Box (3M,) float32          | prior box centres (m, prior frame)              |
| extents           | Box (3M,) float32          | prior box side lengths (m)                      |
| class_ids         | MultiDiscrete (M,) of C    | taxonomy class index (categorical, one-hot it)  |
| valid             | MultiBinary (M,)           | the row holds an object                         |
| visited           | MultiBinary (M,)           | the object was inspected                        |
| observed          | MultiBinary (M,)           | an inspection could see it                      |
| detected          | MultiBinary (M,)           | the sensor reported a change                    |
| object_distances  | Box (M,) float32           | driving distance from the robot's last stop (m) |
| variability       | Box (3M,) float32 [0, 1]   | predicted p(state, position, instance change)   |
| changes_to_find   | Box (1,) float32           | changes still to detect before the end          |
| robot_pose        | Box (3,) float32           | base x, y (m), yaw (rad)                        |
| distance          | Box (1,) float32           | metres driven so far                            |

Per-object 3-vectors are flattened row-major (``obs["centroids"].reshape(M, 3)`` gives them
back): every entry is 1-D, as Stable-Baselines3's checker and ``MultiInputPolicy`` want.
``variability`` is there only when the env was given predictions (``gymnasium.make`` gives the
shipped DeltaVSG's by default). ``object_distances`` are grid shortest paths on the prior map
from the robot's last stop (the start pose, then the viewpoint of the last inspected object)
to each object's viewpoint: the row of :meth:`VSGChangeDetectionEnv.distance_matrix` of that
node; an unreachable viewpoint reads :data:`~vsg_sim.envs.config.UNREACHABLE_DISTANCE`.

``"flat"``, one ``Box`` float32 vector of ``M * F + 1`` values: ``M`` rows of the ``F``
per-object features of :func:`flat_object_features` (:func:`flat_feature_names`), then
``changes_to_find``. A planner that holds only the prior map's arrays builds the same rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from vsg_sim.data.scene import Scan
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.envs.config import COORD_LIMIT, DISTANCE_LIMIT, UNREACHABLE_DISTANCE, EnvConfig
from vsg_sim.envs.pair_world import PairWorld

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: Number of NYU40 groups (+1 for "no group"): the class encoding of the flat variant.
NUM_GROUPS = 41
#: Per-object columns of the flat variant before the group one-hot and the variability.
FLAT_BASE_FEATURES = ("valid", "visited", "detected", "distance", "has_state", "movable")


class VariabilitySource(Protocol):
    """Predicted change probabilities of a prior scan's objects, as arrays (model-free here).

    Returns ``(instance_ids (K,) int64, probabilities (K, 3) float64)``, columns state,
    position, instance; every inspectable object of ``scan`` must be among the ids.
    """

    def __call__(self, scan: Scan) -> tuple[IntArray, FloatArray]: ...


class VariabilityTable:
    """Predictions computed once, as arrays: scan id -> (instance ids, (K, 3) probabilities).

    A picklable :class:`VariabilitySource` for vector envs: workers get the table, not a model
    (no torch in them). A scan that is not in the table raises ``KeyError`` naming it.
    """

    def __init__(self, table: dict[str, tuple[IntArray, FloatArray]]) -> None:
        self.table = {
            str(k): (np.asarray(ids, np.int64), np.asarray(p, np.float64))
            for k, (ids, p) in table.items()
        }

    def __call__(self, scan: Scan) -> tuple[IntArray, FloatArray]:
        try:
            return self.table[scan.scan_id]
        except KeyError:
            raise KeyError(
                f"no precomputed predictions for scan {scan.scan_id} "
                f"({len(self.table)} scans in the table)"
            ) from None

    def __len__(self) -> int:
        return len(self.table)


@dataclass(frozen=True)
class EpisodeObjects:
    """The prior-map arrays of a pair's ``N`` inspectable objects that observations show.

    Attributes:
        centroids, extents: (N, 3) prior boxes (m).
        class_ids: (N,) taxonomy class index.
        has_state: (N,) the prior object carries a state.
    """

    centroids: FloatArray
    extents: FloatArray
    class_ids: IntArray
    has_state: BoolArray

    @staticmethod
    def of(layout: PairWorld) -> EpisodeObjects:
        rows = layout.prior_rows
        return EpisodeObjects(
            centroids=layout.prior.centroids[rows].copy(),
            extents=layout.prior.extents[rows].copy(),
            class_ids=layout.prior.class_ids[rows].copy(),
            has_state=np.array([bool(layout.prior.states[r]) for r in rows], dtype=bool),
        )


def flat_feature_names(with_variability: bool) -> tuple[str, ...]:
    """Names of the ``F`` per-object columns of the flat variant, in order."""
    groups = tuple(f"group_{g}" for g in range(NUM_GROUPS))
    probs = ("p_state", "p_position", "p_instance") if with_variability else ()
    return FLAT_BASE_FEATURES + groups + probs


@dataclass(frozen=True)
class ClassTables:
    """Per-class lookups of the flat encoding: ``(C,)`` NYU40 group id and movable flag."""

    group: IntArray
    movable: BoolArray

    @staticmethod
    def of(taxonomy: Taxonomy) -> ClassTables:
        group = np.zeros(taxonomy.num_classes, np.int64)
        for i, c in enumerate(taxonomy.classes):
            head = c.nyu40.split(":", 1)[0]
            group[i] = int(head) if head.isdigit() and 0 <= int(head) < NUM_GROUPS else 0
        movable = np.array([c.movable for c in taxonomy.classes], dtype=bool)
        return ClassTables(group, movable)


def flat_object_features(
    max_objects: int,
    class_ids: IntArray,
    has_state: BoolArray,
    visited: BoolArray,
    detected: BoolArray,
    distances: FloatArray,
    variability: FloatArray | None,
    tables: ClassTables,
) -> NDArray[np.float32]:
    """(M, F) per-object rows of the flat variant from ``N`` objects' arrays.

    Args:
        class_ids, has_state, visited, detected: (N,) per object.
        distances: (N,) driving distances from the robot's node (m; inf: unreachable).
        variability: (N, 3) predicted probabilities, or None (no such columns).
    """
    n = len(class_ids)
    f = len(flat_feature_names(variability is not None))
    out = np.zeros((max_objects, f), np.float32)
    out[:n, 0] = 1.0
    out[:n, 1] = visited
    out[:n, 2] = detected
    out[:n, 3] = capped_distances(distances)
    out[:n, 4] = has_state
    out[:n, 5] = tables.movable[class_ids]
    base = len(FLAT_BASE_FEATURES)
    out[np.arange(n), base + tables.group[class_ids]] = 1.0
    if variability is not None:
        out[:n, base + NUM_GROUPS :] = variability
    return out


def capped_distances(distances: FloatArray) -> FloatArray:
    """Distances with unreachable (inf) and anything beyond set to ``UNREACHABLE_DISTANCE``."""
    d = np.asarray(distances, dtype=np.float64)
    return np.where(np.isfinite(d), np.minimum(d, UNREACHABLE_DISTANCE), UNREACHABLE_DISTANCE)


class ObservationBuilder:
    """The observation space of one env and the function that fills it.

    Args:
        config: ``max_objects`` and the variant.
        taxonomy: number of classes and the flat class encoding.
        with_variability: include the predicted probabilities.
    """

    def __init__(self, config: EnvConfig, taxonomy: Taxonomy, with_variability: bool) -> None:
        self.max_objects = config.max_objects
        self.variant = config.observation
        self.with_variability = with_variability
        self.num_classes = taxonomy.num_classes
        self.tables = ClassTables.of(taxonomy)
        self.space = self._space()

    def _space(self) -> spaces.Space[np.ndarray] | spaces.Dict:
        m = self.max_objects
        if self.variant == "flat":
            f = len(flat_feature_names(self.with_variability))
            low = np.zeros((m, f), np.float32)
            high = np.ones((m, f), np.float32)
            high[:, 3] = UNREACHABLE_DISTANCE
            low_all = np.concatenate([low.ravel(), [0.0]]).astype(np.float32)
            high_all = np.concatenate([high.ravel(), [float(m)]]).astype(np.float32)
            return spaces.Box(low_all, high_all, dtype=np.float32)
        parts: dict[str, spaces.Space[np.ndarray]] = {
            "centroids": spaces.Box(-COORD_LIMIT, COORD_LIMIT, (3 * m,), np.float32),
            "extents": spaces.Box(0.0, COORD_LIMIT, (3 * m,), np.float32),
            "class_ids": spaces.MultiDiscrete(np.full(m, self.num_classes, np.int64)),
            "valid": spaces.MultiBinary(m),
            "visited": spaces.MultiBinary(m),
            "observed": spaces.MultiBinary(m),
            "detected": spaces.MultiBinary(m),
            "object_distances": spaces.Box(0.0, UNREACHABLE_DISTANCE, (m,), np.float32),
            "changes_to_find": spaces.Box(0.0, float(m), (1,), np.float32),
            "robot_pose": spaces.Box(
                np.array([-COORD_LIMIT, -COORD_LIMIT, -math.pi], np.float32),
                np.array([COORD_LIMIT, COORD_LIMIT, math.pi], np.float32),
                dtype=np.float32,
            ),
            "distance": spaces.Box(0.0, DISTANCE_LIMIT, (1,), np.float32),
        }
        if self.with_variability:
            parts["variability"] = spaces.Box(0.0, 1.0, (3 * m,), np.float32)
        return spaces.Dict(parts)

    def build(
        self,
        objects: EpisodeObjects,
        visited: BoolArray,
        observed: BoolArray,
        detected: BoolArray,
        distances: FloatArray,
        changes_to_find: int,
        total_distance: float,
        variability: FloatArray | None,
        pose: FloatArray,
    ) -> dict[str, np.ndarray] | NDArray[np.float32]:
        """Fresh arrays (never shared buffers: vector envs and check_env keep them).

        Args:
            objects: the pair's ``N`` objects.
            visited, observed, detected: (max_objects,) bool task state.
            distances: (N,) driving distances from the robot's last stop (m, inf: unreachable).
            changes_to_find: changes still to detect.
            total_distance: metres driven so far.
            variability: (N, 3) predicted probabilities, or None.
            pose: (3,) the base's x, y, yaw.
        """
        m = self.max_objects
        n = len(objects.class_ids)
        class_ids = objects.class_ids
        remaining = np.array([max(changes_to_find, 0)], np.float32)
        if self.variant == "flat":
            feats = flat_object_features(
                m,
                class_ids,
                objects.has_state,
                visited[:n],
                detected[:n],
                distances,
                variability,
                self.tables,
            )
            return np.concatenate([feats.ravel(), remaining])
        centroids = np.zeros((m, 3), np.float32)
        extents = np.zeros((m, 3), np.float32)
        classes = np.zeros(m, np.int64)
        valid = np.zeros(m, np.int8)
        dist = np.zeros(m, np.float32)
        centroids[:n] = objects.centroids
        extents[:n] = objects.extents
        classes[:n] = class_ids
        valid[:n] = 1
        dist[:n] = capped_distances(distances)
        pose32 = np.asarray(pose, dtype=np.float64).astype(np.float32)
        pose32[2] = np.clip(pose32[2], -math.pi, math.pi)
        out: dict[str, np.ndarray] = {
            "centroids": centroids.ravel(),
            "extents": extents.ravel(),
            "class_ids": classes,
            "valid": valid,
            "visited": visited.astype(np.int8),
            "observed": observed.astype(np.int8),
            "detected": detected.astype(np.int8),
            "object_distances": dist,
            "changes_to_find": remaining,
            "robot_pose": pose32,
            "distance": np.array([total_distance], np.float32),
        }
        if self.with_variability:
            probs = np.zeros((m, 3), np.float32)
            if variability is not None:
                probs[:n] = variability
            out["variability"] = probs.ravel()
        return out


__all__ = [
    "FLAT_BASE_FEATURES",
    "NUM_GROUPS",
    "ClassTables",
    "EpisodeObjects",
    "ObservationBuilder",
    "VariabilitySource",
    "VariabilityTable",
    "capped_distances",
    "flat_feature_names",
    "flat_object_features",
]
