"""The episode loop: a planner chooses, an inspector drives and senses, until n changes are found.

This is the only loop that runs a planner; the benchmark, the RL evaluation, the recordings
and :func:`simulate_on_matrix` all call :func:`run_episode`. What differs between them is the
:class:`Inspector`, the world side of an episode:

* :class:`MatrixInspector` (here): legs read from a distance matrix, the sensor reports the
  given changes exactly (no physics; the fast path of tests and studies);
* :class:`vsg_sim.envs.inspection.EnvInspector`: the MuJoCo base drives to the viewpoint and
  the env's change sensor reports (range, line of sight, noise), also for other objects it
  observes on the way (``sensing="viewpoint"``).

A faster inspector is another implementation of the same protocol, tested to give the same
:class:`EpisodeTrace` as the one it replaces on the same seeds.

Rules of the loop (the same for every inspector):

* the planner sees an :class:`~vsg_sim.planners.base.Observation` before every choice;
* a leg costs what the inspector drove, or ``charge[node, target + 1]`` when a charge matrix
  is given (a protocol that pays tours on other geometry than it plans them on);
* every object the inspector sensed is marked visited; a change is *found* when the sensor
  reported it and ``counts`` says it is of a kind that counts (false alarms and kinds that do
  not count are never found); the distance of the k-th found change is recorded;
* the episode ends when ``problem.n_changes`` changes were found (success), the planner stops,
  or the inspector says its world ended the episode. A planner never revisits an object, so an
  episode has at most N steps; more is a broken planner and raises.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsg_sim.planners.base import Observation, Planner, PlanningProblem, RealisedChanges, _as_bool

__all__ = [
    "EpisodeTrace",
    "Inspection",
    "Inspector",
    "MatrixInspector",
    "Pose",
    "run_episode",
    "simulate_on_matrix",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
#: ``(x, y, yaw)`` of the base, metres and radians, in the prior map's frame.
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Inspection:
    """What one inspection did.

    Attributes:
        distance: metres driven on the leg to the target's viewpoint.
        sensed: ``(object, reported a change)`` for every object sensed at the stop (the
            target first).
        trajectory: poses along the leg.
        ended: the inspector's world ended the episode (e.g. the env truncated it).
    """

    distance: float
    sensed: tuple[tuple[int, bool], ...]
    trajectory: tuple[Pose, ...] = ()
    ended: bool = False


class Inspector(Protocol):
    """The world side of an episode: drives to an object's viewpoint and senses there."""

    def start(self) -> tuple[Pose, ...]:
        """Poses of the trajectory before the first leg (the start, or nothing when the
        first leg's trajectory already begins with it)."""
        ...

    def inspect(self, target: int) -> Inspection:
        """Drive to object ``target``'s viewpoint and sense."""
        ...


@dataclass
class EpisodeTrace:
    """One planner's episode.

    Attributes:
        order: object indices in visiting order.
        distance: metres charged in total (to the n-th found change on success).
        distance_to_change: metres charged when the 1st, 2nd, ... change was found.
        success: ``n`` changes were found.
        trajectory: the poses the base went through, start included.
        sensed: every object the inspector sensed, in the order it was first sensed (what the
            robot observed of the scene; a long-term belief learns from exactly these).
        info: what the planner reported of the episode when it ended (:meth:`Planner.
            episode_info <vsg_sim.planners.base.Planner.episode_info>`), e.g. ``{"exact":
            False, "fallback": "expected_distance"}`` of the Bayes-optimal planner.
    """

    order: list[int] = field(default_factory=list)
    distance: float = 0.0
    distance_to_change: list[float] = field(default_factory=list)
    success: bool = False
    trajectory: list[Pose] = field(default_factory=list)
    sensed: list[int] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Inspections made."""
        return len(self.order)

    @property
    def n_found(self) -> int:
        """Changes found."""
        return len(self.distance_to_change)


def run_episode(
    planner: Planner,
    problem: PlanningProblem,
    inspector: Inspector,
    *,
    realised: RealisedChanges | None = None,
    counts: ArrayLike | None = None,
    charge: ArrayLike | None = None,
) -> EpisodeTrace:
    """Run ``planner`` on ``problem`` against ``inspector`` until ``problem.n_changes`` are found.

    Args:
        planner: reset here with ``problem`` (and ``realised`` when it needs it).
        problem: what the planner knows; ``problem.distances`` is what it plans on.
        inspector: the world side.
        realised: the episode's changes, for planners that need them.
        counts: ``(N,)`` bool, changes of these objects count; ``None``: every reported one.
        charge: ``(N + 1, N + 1)`` what a leg costs instead of the metres driven.

    Raises:
        RuntimeError: the planner makes more than N inspections (it must never revisit).
    """
    n = problem.n_objects
    counted = np.ones(n, dtype=bool) if counts is None else _as_bool(counts, (n,), "counts")
    cost = None if charge is None else np.asarray(charge, dtype=np.float64)
    if cost is not None and cost.shape != (n + 1, n + 1):
        raise ValueError(f"charge must have shape ({n + 1}, {n + 1}), got {cost.shape}")
    planner.reset(problem, realised)
    trace = EpisodeTrace(trajectory=list(inspector.start()))
    visited = np.zeros(n, dtype=bool)
    changed = np.zeros(n, dtype=bool)
    node = 0
    for _ in range(n + 1):
        target = planner.next_target(Observation(node, visited, changed, trace.distance))
        if target is None:
            return _finished(trace, planner)
        inspection = inspector.inspect(target)
        trace.order.append(target)
        trace.trajectory.extend(inspection.trajectory)
        trace.distance += float(inspection.distance if cost is None else cost[node, target + 1])
        visited, changed = visited.copy(), changed.copy()  # observations are immutable
        for j, reported in inspection.sensed:
            if not visited[j]:
                trace.sensed.append(j)
            visited[j] = True
            if reported and counted[j] and not changed[j]:
                changed[j] = True
                trace.distance_to_change.append(trace.distance)
        node = target + 1
        if trace.n_found >= problem.n_changes:
            trace.success = True
            return _finished(trace, planner)
        if inspection.ended:
            return _finished(trace, planner)
    raise RuntimeError(f"planner {planner.name!r} made more than {n} inspections of {n} objects")


def _finished(trace: EpisodeTrace, planner: Planner) -> EpisodeTrace:
    """``trace`` with what the planner reports of the episode, asked once at its end."""
    trace.info = dict(planner.episode_info())
    return trace


class MatrixInspector:
    """Legs from a distance matrix, exact sensing of given changes (no physics).

    Args:
        distances: ``(N + 1, N + 1)`` metres; node 0 the start, node ``i + 1`` object ``i``.
        reported: ``(N,)`` bool, what the sensor reports at each object.
        points: ``N + 1`` poses of the start and of each object's inspection point, for the
            trajectory (``None``: no trajectory).
    """

    def __init__(
        self,
        distances: ArrayLike,
        reported: ArrayLike,
        points: Sequence[Pose] | None = None,
    ) -> None:
        self.distances = np.asarray(distances, dtype=np.float64)
        n = self.distances.shape[0] - 1
        self.reported = _as_bool(reported, (n,), "reported")
        if points is not None and len(points) != n + 1:
            raise ValueError(f"points must hold {n + 1} poses (start first), got {len(points)}")
        self.points = None if points is None else tuple(points)
        self.node = 0

    def start(self) -> tuple[Pose, ...]:
        self.node = 0
        return () if self.points is None else (self.points[0],)

    def inspect(self, target: int) -> Inspection:
        leg = float(self.distances[self.node, target + 1])
        self.node = target + 1
        trajectory = () if self.points is None else (self.points[target + 1],)
        return Inspection(leg, ((target, bool(self.reported[target])),), trajectory)


def simulate_on_matrix(
    planner: Planner,
    problem: PlanningProblem,
    changed_mask: ArrayLike,
    *,
    true_probs: ArrayLike | None = None,
) -> EpisodeTrace:
    """``planner`` on the distance matrix alone with noiseless sensing of ``changed_mask``.

    The planner's needs are met from the arguments (:func:`vsg_sim.planners.registry.
    prepare_planner`): the model's probabilities are ``problem.change_probs``, the true ones
    ``true_probs``, the realised changes ``changed_mask``.
    """
    from vsg_sim.planners.needs import Need
    from vsg_sim.planners.registry import problem_for

    changed = _as_bool(changed_mask, (problem.n_objects,), "changed_mask")
    supply = {
        Need.MODEL_PROBABILITIES: problem.change_probs,
        Need.TRUE_PROBABILITIES: None if true_probs is None else np.asarray(true_probs),
        Need.REALISED_CHANGES: changed,
    }
    ready, realised = problem_for(type(planner), problem, supply.__getitem__)
    return run_episode(
        planner, ready, MatrixInspector(problem.distances, changed), realised=realised
    )
