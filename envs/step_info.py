"""What :meth:`VSGChangeDetectionEnv.step` reports in ``info``, for either kind of step.

An inspection (the base drove to an object and sensed) and a no-op (a masked action under
``invalid_action="noop"``) share the episode's running totals (:class:`EpisodeTally`) and
the keys of the drive; the key order is part of what the env reports, so it is kept fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.envs.odometry import Odometry
from vsg_sim.envs.robot import DriveResult
from vsg_sim.envs.sensing import Reading

FloatArray = NDArray[np.float64]


def as_tuples(traj: FloatArray) -> tuple[tuple[float, float, float], ...]:
    """A (K, 3) trajectory as a tuple of (x, y, yaw): variable-length arrays in ``info`` break
    vector envs' batching; ``np.asarray(info["trajectory"])`` gives the array back."""
    return tuple((float(x), float(y), float(t)) for x, y, t in traj)


@dataclass(frozen=True)
class EpisodeTally:
    """The episode's totals after a step, as every step's ``info`` reports them."""

    total_distance: float
    changes_found: int
    false_detections: int
    n_required: int
    total_sim_steps: int
    action_mask: NDArray[np.int8]


def inspection_info(
    tally: EpisodeTally,
    drive: DriveResult,
    object_id: int,
    sensed: tuple[tuple[int, Reading], ...],
    start_pose: FloatArray,
) -> dict[str, Any]:
    """The ``info`` of a step that inspected ``object_id`` (``sensed[0]`` is its reading)."""
    return {
        "invalid_action": False,
        "distance": drive.distance,
        "penalty": 0.0,
        "total_distance": tally.total_distance,
        "changes_found": tally.changes_found,
        "false_detections": tally.false_detections,
        "n_required": tally.n_required,
        "object_id": object_id,
        "reading": sensed[0][1],
        "sensed": sensed,
        "reached": drive.reached,
        "trajectory": as_tuples(drive.trajectory),
        "start_pose": start_pose,
        "sim_steps": drive.sim_steps,
        "sim_time": drive.sim_time,
        "total_sim_steps": tally.total_sim_steps,
        "action_mask": tally.action_mask,
    }


def noop_info(tally: EpisodeTally, action: Any, penalty: float, pose: FloatArray) -> dict[str, Any]:
    """The ``info`` of a no-op step on masked ``action``: the base stays at ``pose``."""
    return {
        "invalid_action": True,
        "action": repr(action),
        "distance": 0.0,
        "penalty": penalty,
        "total_distance": tally.total_distance,
        "changes_found": tally.changes_found,
        "false_detections": tally.false_detections,
        "n_required": tally.n_required,
        "trajectory": as_tuples(pose[None, :]),
        "sensed": (),
        "sim_steps": 0,
        "sim_time": 0.0,
        "total_sim_steps": tally.total_sim_steps,
        "action_mask": tally.action_mask,
    }


def odometry_info(
    odometry: Odometry, drive: DriveResult, true_pose: FloatArray, settled: bool
) -> dict[str, Any]:
    """The keys an inspection's ``info`` adds under odometry drift (``settled``: the drive's
    trajectory ends with its rest pose, ``episodic_drives``): the true and believed pose
    after the step, the believed trajectory along ``drive``'s true one, the error now."""
    return {
        "true_pose": np.asarray(true_pose, dtype=np.float64).copy(),
        "believed_pose": odometry.believed(true_pose),
        "believed_trajectory": as_tuples(odometry.believed_trajectory(drive.trajectory, settled)),
        "odometry_error": odometry.error.copy(),
    }


__all__ = ["EpisodeTally", "as_tuples", "inspection_info", "noop_info", "odometry_info"]
