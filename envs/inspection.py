"""The env as the world side of the episode loop, and the planning problem of its episode.

:class:`EnvInspector` is the :class:`~vsg_sim.planners.episode.Inspector` of
``VSGChangeDetection-v0``: each inspection is one ``env.step``, the MuJoCo base drives to the
target's viewpoint and the env's change sensor reports (range, line of sight, noise; with
``sensing="viewpoint"`` every object observed from the stop). :func:`planning_problem` is the
:class:`~vsg_sim.planners.base.PlanningProblem` of the env's current episode, in the env's
object (action) order. The benchmark and the RL evaluation both build their episodes from
these two.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.planners.base import PlanningProblem
from vsg_sim.planners.episode import Inspection, Pose

__all__ = ["EnvInspector", "planning_problem"]

FloatArray = NDArray[np.float64]


class EnvInspector:
    """Inspections by stepping a reset ``VSGChangeDetectionEnv``.

    Args:
        env: the unwrapped env, reset on the episode.
        reveal_labels: the base drives as usual, but a visit reveals the object's labels
            instead of the sensor's reading (the published protocol's sensing): the target is
            reported as changed and the episode's ``counts`` decide; no false detections.

    Attributes:
        sim_steps: MuJoCo steps so far in the episode (the env's ``total_sim_steps``).
        false_detections: sensor reports of changes that did not happen, so far.
        believed_trajectory: under odometry drift (``EnvConfig.odometry``), the poses the
            base believed it went through, leg by leg (``info["believed_trajectory"]``);
            empty without drift.
    """

    def __init__(self, env: Any, reveal_labels: bool = False) -> None:
        self.env = env
        self.reveal_labels = reveal_labels
        self.sim_steps = 0
        self.false_detections = 0
        self.believed_trajectory: list[Pose] = []
        config = getattr(env, "config", None)
        self._drift = bool(config is not None and config.odometry.noisy)

    def start(self) -> tuple[Pose, ...]:
        return ()  # the first leg's trajectory begins at the start pose

    def inspect(self, target: int) -> Inspection:
        _, _, terminated, truncated, info = self.env.step(target)
        self.sim_steps = int(info["total_sim_steps"])
        if self._drift:
            self.believed_trajectory.extend(info.get("believed_trajectory", info["trajectory"]))
        readings = info.get("sensed") or ((target, info["reading"]),)
        sensed = tuple((int(j), bool(r.changed)) for j, r in readings)
        if self.reveal_labels:
            sensed = ((target, True),)
        else:
            self.false_detections = int(info["false_detections"])
        return Inspection(
            distance=float(info["distance"]),
            sensed=sensed,
            trajectory=tuple(info["trajectory"]),
            ended=bool(terminated or truncated),
        )


def planning_problem(
    env: Any,
    distances: FloatArray,
    n: int,
    seed: int,
    supports: NDArray[np.int64] | None = None,
) -> PlanningProblem:
    """The planning problem of the env's current episode (no change probabilities: a planner's
    needs add them, :func:`vsg_sim.planners.registry.prepare_planner`).

    Args:
        env: a reset unwrapped ``VSGChangeDetectionEnv`` (its objects, in action order, and
            its prior scan).
        distances: ``(N + 1, N + 1)`` what tours are planned on; row/column 0 the start.
        n: changes to find.
        seed: seeds the planner's generator.
        supports: ``(N,)`` support indices (see ``PlanningProblem``), or None.
    """
    ids = env.object_ids
    prior = env.prior_scan.objects
    rows = np.searchsorted(prior.instance_ids, ids)
    return PlanningProblem(
        instance_ids=ids,
        class_ids=prior.class_ids[rows],
        centroids=prior.centroids[rows],
        structural=np.zeros(len(ids), dtype=bool),
        distances=distances,
        n_changes=n,
        has_state=prior.has_state()[rows],
        labels=tuple(prior.labels[int(r)] for r in rows),
        rng=np.random.default_rng(seed),
        supports=supports,
        line_of_sight=env.line_of_sight(),
    )
