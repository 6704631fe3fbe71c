"""Planner interface: the problem a planner sees, what it observes, and a matrix-only simulator.

Indexing convention (used by every planner and by the env)
---------------------------------------------------------
* ``N`` objects of the prior map, in the prior map's order (sorted instance ids); an *object
  index* ``i`` is a row of these arrays, **not** an instance id.
* The driving-distance matrix ``distances`` has shape ``(N+1, N+1)``: node ``0`` is the robot's
  start pose, node ``i + 1`` is the viewpoint of object ``i``. Metres, as driven by the base
  (the env's navigation module computes them).
* :meth:`Planner.next_target` returns an object index (``0 <= i < N``) or ``None`` (stop).

The loop (one implementation, :func:`vsg_sim.planners.episode.run_episode`)::

    planner.reset(problem)                      # the oracle: reset(problem, realised)
    obs = Observation.initial(problem.n_objects)
    while (i := planner.next_target(obs)) is not None:
        drive to node i + 1, sense object i
        obs = obs.after_visit(i, changed=..., distance=...)

Planners see only the prior map, the robot's node and what was sensed so far, plus what their
class declares in ``needs`` (:mod:`vsg_sim.planners.needs`): a model's or the true change
probabilities, per-class rates, a policy, or (the oracle) the :class:`RealisedChanges`.
Planners that read ground truth are marked so in every table.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.needs import GROUND_TRUTH_NEEDS, PROBABILITY_NEEDS, Need
from vsg_sim.planners.tsp import TspConfig, solve_open_path, validate_distance_matrix

__all__ = [
    "INSTANCE",
    "POSITION",
    "STATE",
    "Observation",
    "Planner",
    "PlanningProblem",
    "RealisedChanges",
    "combine_change_probabilities",
    "plan_path",
]

STATE, POSITION, INSTANCE = 0, 1, 2
"""Columns of the ``(N, 3)`` change probabilities (same order as ``vsg_sim.data.labels``)."""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def _as_bool(x: ArrayLike, shape: tuple[int, ...], name: str) -> BoolArray:
    arr = np.asarray(x)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if arr.dtype != np.bool_:
        if not np.isin(arr, (0, 1)).all():
            raise ValueError(f"{name} must be boolean (or 0/1), got dtype {arr.dtype}")
        arr = arr.astype(bool)
    return arr


def _as_probs(x: ArrayLike, n: int, name: str) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (n, 3):
        raise ValueError(
            f"{name} must have shape ({n}, 3) (state, position, instance), got {arr.shape}"
        )
    if not np.isfinite(arr).all() or (arr < 0).any() or (arr > 1).any():
        raise ValueError(f"{name} must hold finite probabilities in [0, 1]")
    return arr


def combine_change_probabilities(
    probs: ArrayLike, has_state: ArrayLike | None = None
) -> FloatArray:
    """One change probability per object from the three variabilities.

    ``p_change = 1 - (1 - p_state * s) (1 - p_position) (1 - p_instance)``, where ``s`` is 1 for
    objects that carry a state and 0 otherwise (a state change is undefined without a state).
    The three events are treated as independent. This is the probability that the change sensor
    reports *some* change at the object, which is what "find n changed objects" counts.

    Args:
        probs: ``(N, 3)`` probabilities, columns state, position, instance.
        has_state: ``(N,)`` bool, or None for "every object has a state".

    Returns:
        ``(N,)`` float64 in ``[0, 1]``.
    """
    arr = np.asarray(probs, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"probs must have shape (N, 3), got {arr.shape}")
    p = _as_probs(arr, arr.shape[0], "probs")
    ps = p[:, STATE]
    if has_state is not None:
        ps = ps * _as_bool(has_state, (p.shape[0],), "has_state")
    return 1.0 - (1.0 - ps) * (1.0 - p[:, POSITION]) * (1.0 - p[:, INSTANCE])


@dataclass(frozen=True)
class PlanningProblem:
    """Everything a (non-oracle) planner may know before it starts. ``N`` objects.

    Attributes:
        instance_ids: ``(N,)`` int64 instance ids of the prior map (row order = object index).
        class_ids: ``(N,)`` int64 taxonomy class ids.
        centroids: ``(N, 3)`` float64 prior-map box centres, metres (world frame).
        structural: ``(N,)`` bool; structural objects (walls, floor, ...) are never targets.
        distances: ``(N+1, N+1)`` float64 driving distances, metres; node 0 = robot start,
            node ``i+1`` = viewpoint of object ``i``. Square, finite, non-negative.
        n_changes: number of changed objects to find (``n >= 1``).
        change_probs: ``(N, 3)`` predicted probabilities (state, position, instance), e.g. from
            DeltaVSG; None when the planner does not use predictions.
        has_state: ``(N,)`` bool, objects that carry a state; None = all.
        labels: ``N`` class labels (for logs), or None.
        rng: the planner's random generator (seeded by the caller; planners may consume it).
        supports: ``(N,)`` int64, the object index each object stands / lies on, hangs on or
            is inside of in the prior map (-1: none among the problem's objects); None when
            unknown.
        line_of_sight: ``(N,)`` int64 >= 0, probe points of each object in line of sight
            from its viewpoint on the prior map (0: none); None when unknown. The robot's
            own forecast of how well it will sense each object (no ground truth).
    """

    instance_ids: IntArray
    class_ids: IntArray
    centroids: FloatArray
    structural: BoolArray
    distances: FloatArray
    n_changes: int
    change_probs: FloatArray | None = None
    has_state: BoolArray | None = None
    labels: tuple[str, ...] | None = None
    rng: np.random.Generator = field(
        default_factory=lambda: np.random.default_rng(0), compare=False, repr=False
    )
    supports: IntArray | None = None
    line_of_sight: IntArray | None = None

    def __post_init__(self) -> None:
        ids = np.asarray(self.instance_ids)
        if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"instance_ids must be a 1-D integer array, got {ids!r}")
        n = ids.shape[0]
        if np.unique(ids).size != n:
            raise ValueError("instance_ids must be unique")
        object.__setattr__(self, "instance_ids", ids.astype(np.int64))
        cls = np.asarray(self.class_ids)
        if cls.shape != (n,) or not np.issubdtype(cls.dtype, np.integer):
            raise ValueError(f"class_ids must be an integer array of shape ({n},), got {cls.shape}")
        object.__setattr__(self, "class_ids", cls.astype(np.int64))
        cen = np.asarray(self.centroids, dtype=np.float64)
        if cen.shape != (n, 3) or not np.isfinite(cen).all():
            raise ValueError(f"centroids must be finite with shape ({n}, 3), got {cen.shape}")
        object.__setattr__(self, "centroids", cen)
        object.__setattr__(self, "structural", _as_bool(self.structural, (n,), "structural"))
        dist = validate_distance_matrix(self.distances, "distances")
        if dist.shape != (n + 1, n + 1):
            raise ValueError(
                f"distances must have shape (N+1, N+1) = ({n + 1}, {n + 1}) "
                f"(row/col 0 = robot start), got {dist.shape}"
            )
        object.__setattr__(self, "distances", dist)
        if isinstance(self.n_changes, bool) or int(self.n_changes) != self.n_changes:
            raise ValueError(f"n_changes must be an integer, got {self.n_changes!r}")
        if self.n_changes < 1:
            raise ValueError(f"n_changes must be >= 1, got {self.n_changes}")
        object.__setattr__(self, "n_changes", int(self.n_changes))
        if self.change_probs is not None:
            object.__setattr__(
                self, "change_probs", _as_probs(self.change_probs, n, "change_probs")
            )
        if self.has_state is not None:
            object.__setattr__(self, "has_state", _as_bool(self.has_state, (n,), "has_state"))
        if self.labels is not None and len(self.labels) != n:
            raise ValueError(f"labels must have {n} entries, got {len(self.labels)}")
        if self.supports is not None:
            sup = np.asarray(self.supports)
            if sup.shape != (n,) or not np.issubdtype(sup.dtype, np.integer):
                raise ValueError(f"supports must be an integer array of shape ({n},), got {sup!r}")
            if ((sup < -1) | (sup >= n)).any():
                raise ValueError(f"supports must hold object indices in [-1, {n}), got {sup!r}")
            object.__setattr__(self, "supports", sup.astype(np.int64))
        if self.line_of_sight is not None:
            los = np.asarray(self.line_of_sight)
            if los.shape != (n,) or not np.issubdtype(los.dtype, np.integer) or (los < 0).any():
                raise ValueError(
                    f"line_of_sight must be a non-negative integer array of shape ({n},), "
                    f"got {los!r}"
                )
            object.__setattr__(self, "line_of_sight", los.astype(np.int64))
        if not isinstance(self.rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(self.rng).__name__}")

    @property
    def n_objects(self) -> int:
        """``N``."""
        return int(self.instance_ids.shape[0])

    @property
    def candidates(self) -> IntArray:
        """``(C,)`` object indices a planner may visit (the non-structural objects)."""
        return np.flatnonzero(~self.structural).astype(np.int64)


@dataclass(frozen=True)
class RealisedChanges:
    """The changes of this episode: what only a planner that needs ``REALISED_CHANGES`` (the
    clairvoyant oracle) may read. ``N`` objects.

    Attributes:
        changed: ``(N,)`` bool, the object changed in a way that counts and can be found.
    """

    changed: BoolArray

    def __post_init__(self) -> None:
        ch = np.asarray(self.changed)
        if ch.ndim != 1:
            raise ValueError(f"changed must be 1-D, got shape {ch.shape}")
        object.__setattr__(self, "changed", _as_bool(ch, ch.shape, "changed"))


@dataclass(frozen=True)
class Observation:
    """What the robot knows after some visits. ``N`` objects.

    Attributes:
        current_node: the robot's node in ``distances`` (0 = start, ``i+1`` = object ``i``).
        visited: ``(N,)`` bool, objects sensed so far (the env may also mark objects it sensed
            on the way; planners skip them).
        changed: ``(N,)`` bool, the sensor reported a change; False wherever not visited.
        distance: metres driven so far.
    """

    current_node: int
    visited: BoolArray
    changed: BoolArray
    distance: float = 0.0

    def __post_init__(self) -> None:
        vis = np.asarray(self.visited)
        if vis.ndim != 1:
            raise ValueError(f"visited must be 1-D, got shape {vis.shape}")
        n = vis.shape[0]
        object.__setattr__(self, "visited", _as_bool(vis, (n,), "visited"))
        object.__setattr__(self, "changed", _as_bool(self.changed, (n,), "changed"))
        if (self.changed & ~self.visited).any():
            raise ValueError("changed marks objects that were not visited")
        if int(self.current_node) != self.current_node or not 0 <= self.current_node <= n:
            raise ValueError(f"current_node must be in [0, {n}], got {self.current_node!r}")
        object.__setattr__(self, "current_node", int(self.current_node))
        if not (np.isfinite(self.distance) and self.distance >= 0):
            raise ValueError(f"distance must be finite and >= 0, got {self.distance}")

    @classmethod
    def initial(cls, n_objects: int) -> Observation:
        """At the start node, nothing sensed."""
        z = np.zeros(n_objects, dtype=bool)
        return cls(0, z, z.copy(), 0.0)

    @property
    def n_found(self) -> int:
        """Number of changed objects found so far."""
        return int(self.changed.sum())

    def after_visit(self, target: int, changed: bool, distance: float) -> Observation:
        """A new observation: the robot drove ``distance`` metres to object ``target``."""
        vis = self.visited.copy()
        ch = self.changed.copy()
        vis[target] = True
        ch[target] = bool(changed)
        return Observation(target + 1, vis, ch, self.distance + float(distance))


def plan_path(
    problem: PlanningProblem,
    from_node: int,
    objects: ArrayLike,
    tsp_config: TspConfig | None = None,
) -> list[int]:
    """Open TSP path from ``from_node`` over ``objects`` (object indices); returns object indices."""
    obj = np.asarray(objects, dtype=np.int64)
    if obj.size == 0:
        return []
    res = solve_open_path(problem.distances, from_node, obj + 1, tsp_config)
    return [node - 1 for node in res.order]


class Planner(abc.ABC):
    """Base class of interactive planners.

    A subclass sets ``name`` (its registry name), ``label`` (how tables and figures name it),
    ``colour`` (``#rrggbb``, the same in every figure) and ``needs`` (what it reads besides the
    prior map, :class:`~vsg_sim.planners.needs.Need`), and implements :meth:`_reset` and
    :meth:`_next_target`. The public methods check the contract: the realised changes only for
    planners that need them, probabilities present where needed, a stop once ``n`` changes are
    found, never a structural, visited or out-of-range target.
    """

    name: ClassVar[str] = "planner"
    label: ClassVar[str] = ""
    colour: ClassVar[str] = ""
    needs: ClassVar[frozenset[Need]] = frozenset()
    #: Derived from ``needs``: the planner reads ground truth (marked ``*`` in tables).
    reads_ground_truth: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        needs = frozenset(Need(n) for n in cls.needs)
        if len(needs & PROBABILITY_NEEDS) > 1:
            raise TypeError(f"planner {cls.name!r}: at most one of {sorted(PROBABILITY_NEEDS)}")
        cls.needs = needs
        cls.reads_ground_truth = bool(needs & GROUND_TRUTH_NEEDS)

    def __init__(self) -> None:
        self._problem: PlanningProblem | None = None

    @classmethod
    def display_name(cls) -> str:
        """``label`` (or ``name``), with ``*`` when the planner reads ground truth."""
        return (cls.label or cls.name) + ("*" if cls.reads_ground_truth else "")

    @property
    def problem(self) -> PlanningProblem:
        if self._problem is None:
            raise RuntimeError(f"planner {self.name!r}: call reset(problem) first")
        return self._problem

    def reset(self, problem: PlanningProblem, realised: RealisedChanges | None = None) -> None:
        """Start an episode on ``problem``.

        Raises:
            PermissionError: realised changes passed to a planner that does not need them.
            ValueError: a need not met (no ``change_probs``, no realised changes), or a size
                mismatch.
        """
        if not isinstance(problem, PlanningProblem):
            raise TypeError(f"problem must be a PlanningProblem, got {type(problem).__name__}")
        wants_realised = Need.REALISED_CHANGES in self.needs
        if realised is not None and not wants_realised:
            raise PermissionError(
                f"planner {self.name!r} does not read the realised changes; "
                "call reset(problem) without them"
            )
        if wants_realised:
            if realised is None:
                raise ValueError(
                    f"planner {self.name!r} reads the realised changes; pass realised="
                )
            if realised.changed.shape != (problem.n_objects,):
                raise ValueError(
                    f"realised.changed has shape {realised.changed.shape}, "
                    f"expected ({problem.n_objects},)"
                )
        if self.needs & PROBABILITY_NEEDS and problem.change_probs is None:
            (need,) = self.needs & PROBABILITY_NEEDS
            raise ValueError(
                f"planner {self.name!r} needs problem.change_probs ({need.value}, (N, 3)); "
                + (
                    "real data has no true probabilities: leave the planner out"
                    if need is Need.TRUE_PROBABILITIES
                    else "use 'class_prior' or 'coverage' without a model"
                )
            )
        self._problem = problem
        self._reset(problem, realised)

    def next_target(self, observation: Observation) -> int | None:
        """The next object index to visit, or None to stop (n found, or nothing left)."""
        problem = self.problem
        if observation.visited.shape != (problem.n_objects,):
            raise ValueError(
                f"observation has {observation.visited.shape[0]} objects, "
                f"problem has {problem.n_objects}"
            )
        if observation.n_found >= problem.n_changes:
            return None
        target = self._next_target(observation)
        if target is None:
            return None
        target = int(target)
        if not 0 <= target < problem.n_objects:
            raise RuntimeError(f"planner {self.name!r} chose object {target}, out of range")
        if observation.visited[target] or problem.structural[target]:
            raise RuntimeError(
                f"planner {self.name!r} chose object {target}, which is visited or structural"
            )
        return target

    def episode_info(self) -> dict[str, Any]:
        """What the planner reports about the episode it was reset for (copied into
        :attr:`EpisodeTrace.info <vsg_sim.planners.episode.EpisodeTrace.info>`), e.g. that a
        planner fell back to another rule; empty by default."""
        return {}

    @abc.abstractmethod
    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None: ...

    @abc.abstractmethod
    def _next_target(self, observation: Observation) -> int | None: ...


class QueuePlanner(Planner):
    """A planner that follows a precomputed queue and may extend it when the queue runs out."""

    def __init__(self) -> None:
        super().__init__()
        self._queue: list[int] = []

    def _pop_unvisited(self, observation: Observation) -> int | None:
        while self._queue:
            t = self._queue.pop(0)
            if not observation.visited[t]:
                return t
        return None

    def _next_target(self, observation: Observation) -> int | None:
        t = self._pop_unvisited(observation)
        if t is None:
            self._queue = self._refill(observation)
            t = self._pop_unvisited(observation)
        return t

    def _refill(self, observation: Observation) -> list[int]:
        """Called when the queue is exhausted; the default stops."""
        return []
