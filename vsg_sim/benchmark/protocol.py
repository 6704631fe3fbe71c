"""The protocol of a benchmark run: which changes count, how paths are planned and charged,
what the robot senses when it stops.

:class:`Protocol` holds the four switches (``--changes``, ``--metric``, ``--sensing``,
``--charge``); :data:`PROTOCOLS` names the presets (``--protocol default|paper``). The default
is the physically consistent one: every change counts, tours are planned on the driving
distances of the prior map and charged with the metres the MuJoCo base drove, and the sensor
inspects the chosen object from its viewpoint (range and line of sight).

``paper`` is the published active-change-detection protocol: the active change detection
script of the published DeltaVSG code (``src/scripts/task_sim.py``), read line by line. It KEEPS:

* only state and position changes count (removals never do);
* tours are planned on 2-D Euclidean distances between the prior map's object centroids;
* paths are charged on the TARGET scan's 3-D centroids (moved objects where they are now;
  the leg from the robot's start in 2-D, since the start has no 3-D centroid): tours are
  planned on one geometry and paid on another, the reference's "largest inflater";
* visiting an object reveals its labels: no range, no line of sight, no viewpoint; a pair
  qualifies for n by its labelled changes, not by those a sensor could see.

It does NOT keep (defects of that published script): the sum of the three
sigmoids as ranking (VSG-Planner ranks by the combined probability), ``n + 4`` instead of the
paper's ``n + 3``, closed unseeded simulated-annealing tours from object 0 (open paths from the
robot's start, the project's deterministic TSP), structural objects as targets, the wrong
index for removed objects (charged at their prior centroid here), Coverage's change counter
reading labels in map order, objects with both a state and a position change counted twice,
and n = 0 trials.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from vsg_sim.data.labels import INSTANCE, POSITION, STATE, VARIABILITIES

ChangeKind = Literal["state", "position", "instance"]
Metric = Literal["driven", "euclidean", "centroid2d"]
Sensing = Literal["object", "viewpoint", "label"]
Charge = Literal["metric", "target_centroids"]

CHANGE_KINDS: tuple[ChangeKind, ...] = ("state", "position", "instance")
METRICS: tuple[Metric, ...] = ("driven", "euclidean", "centroid2d")
SENSINGS: tuple[Sensing, ...] = ("object", "viewpoint", "label")
CHARGES: tuple[Charge, ...] = ("metric", "target_centroids")

#: A large finite planning cost for viewpoints the base cannot reach: keeps the matrix valid
#: and the object last.
UNREACHABLE_COST = 1e4


@dataclass(frozen=True)
class Protocol:
    """What counts as a change, how tours are planned and paid, what is sensed.

    Attributes:
        changes: the change kinds that count (a non-empty subset of state, position,
            instance). The planners are told too: the probabilities of kinds that do not count
            are zeroed (and, without instance, state and position are weighted by survival).
        metric: what tours are planned on. ``driven``: grid driving distances on the prior map
            (node 0 the robot's start, node i + 1 object i's viewpoint), charged with the
            metres the MuJoCo base really drove. ``euclidean``: straight lines between the
            start and the viewpoints. ``centroid2d``: straight lines between the start and the
            prior map's object centroids, in the floor plane (the published code's planning
            geometry).
        sensing: ``object``: the chosen object is sensed from where the base stopped (range
            2 m, line of sight). ``viewpoint``: as a camera would, every object the sensor
            observes from there (the env's ``sensing="viewpoint"``). ``label``: visiting an
            object reveals its labels (the published code's: no range, no line of sight).
        charge: what a path costs. ``metric``: the metric it was planned on (the driven
            metres for ``driven``). ``target_centroids``: straight 3-D lines between the
            REALISED scan's centroids of the visited objects (the published code's).
    """

    changes: tuple[ChangeKind, ...] = CHANGE_KINDS
    metric: Metric = "driven"
    sensing: Sensing = "object"
    charge: Charge = "metric"

    def __post_init__(self) -> None:
        changes = tuple(self.changes)
        if not changes:
            raise ValueError(f"Protocol.changes needs at least one of {CHANGE_KINDS}")
        bad = [c for c in changes if c not in CHANGE_KINDS]
        if bad:
            raise ValueError(f"Protocol.changes: unknown kinds {bad}; known: {CHANGE_KINDS}")
        if len(set(changes)) != len(changes):
            raise ValueError(f"Protocol.changes lists a kind twice: {list(changes)}")
        # one order everywhere: the label columns'
        object.__setattr__(self, "changes", tuple(c for c in CHANGE_KINDS if c in changes))
        if self.metric not in METRICS:
            raise ValueError(f"Protocol.metric must be one of {METRICS}, got {self.metric!r}")
        if self.sensing not in SENSINGS:
            raise ValueError(f"Protocol.sensing must be one of {SENSINGS}, got {self.sensing!r}")
        if self.charge not in CHARGES:
            raise ValueError(f"Protocol.charge must be one of {CHARGES}, got {self.charge!r}")
        if self.charge == "target_centroids" and self.metric == "driven":
            raise ValueError(
                "Protocol: charge='target_centroids' pays straight lines between centroids; "
                "plan on metric 'centroid2d' or 'euclidean' with it, not 'driven'"
            )

    @property
    def columns(self) -> NDArray[np.bool_]:
        """(3,) bool: which label columns (state, position, instance) count."""
        return np.array([v in self.changes for v in VARIABILITIES])

    @property
    def steps_env(self) -> bool:
        """Whether episodes drive the MuJoCo base (for the driven metres or for sensing)."""
        return self.metric == "driven" or self.sensing != "label"

    def describe(self) -> str:
        """One line for tables: ``changes ... ; metric ...; sensing ...; charge ...``."""
        return (
            f"changes {'+'.join(self.changes)}; planned on {self.metric}; sensing {self.sensing}; "
            f"charged on {'the plan metric' if self.charge == 'metric' else 'target 3-D centroids'}"
        )


#: Named presets of ``--protocol``.
PROTOCOLS: dict[str, Protocol] = {
    "default": Protocol(),
    "paper": Protocol(
        changes=("state", "position"),
        metric="centroid2d",
        sensing="label",
        charge="target_centroids",
    ),
}


def counted_changes(
    y: NDArray[np.bool_], mask: NDArray[np.bool_], protocol: Protocol
) -> NDArray[np.bool_]:
    """(N,) bool: the object has a change of a kind that counts. ``y``, ``mask``: (N, 3)."""
    return np.any(y & mask & protocol.columns[None, :], axis=1)


def counted_probabilities(probs: NDArray[np.float64], protocol: Protocol) -> NDArray[np.float64]:
    """(M, 3) probabilities of the changes that count, from (M, 3) state/position/instance ones.

    Kinds that do not count get 0. Without ``instance``, state and position (probabilities
    given survival, as the labels are defined) are multiplied by the survival probability
    ``1 - p_instance``: a removed object has no state or position change to find.
    """
    p = np.asarray(probs, dtype=np.float64).copy()
    if "instance" not in protocol.changes:
        survive = 1.0 - p[:, INSTANCE]
        p[:, STATE] *= survive
        p[:, POSITION] *= survive
    p[:, ~protocol.columns] = 0.0
    return p


def straight_line_matrix(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(K, K) Euclidean distances between (K, D) points."""
    return np.asarray(np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1))


def target_centroid_matrix(
    start_xy: NDArray[np.float64], centroids: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(N + 1, N + 1) charge matrix of the paper protocol: node 0 the start, node i + 1 the
    object's centroid in the realised scan ((N, 3), prior frame); 3-D between objects, 2-D
    from and to the start (it has no height)."""
    n = centroids.shape[0]
    out = np.zeros((n + 1, n + 1))
    out[1:, 1:] = straight_line_matrix(centroids)
    flat = np.linalg.norm(centroids[:, :2] - start_xy[None, :2], axis=1)
    out[0, 1:] = flat
    out[1:, 0] = flat
    return out
