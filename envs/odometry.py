"""Odometry drift of the base: the pose it believes it is at against the pose it is at.

The base localises by dead reckoning. Each drive adds a Gaussian error to its estimate of
its pose, whose standard deviation grows in proportion to the metres the base actually drove
(``d``, the drive's ``distance``)::

    error += (s_t * d * z_x,  s_t * d * z_y,  s_r * d * z_yaw),    z ~ N(0, I_3)

with ``s_t = OdometryConfig.translation_noise`` (m of drift in x and in y per metre driven)
and ``s_r = OdometryConfig.rotation_noise`` (rad of yaw drift per metre driven); the error
accumulates over the episode (``believed = true + error``, yaw wrapped) and is zero at reset.
A simplification: the yaw error does not feed back into the position drift (the increments
are independent, in the world frame).

What it changes (:meth:`~vsg_sim.envs.pair_world.PairWorld.drive_to` and
:meth:`~vsg_sim.envs.pair_world.PairWorld.move` take an :class:`Odometry`):

* the base plans and steers by its **believed** pose: it plans from where it believes it is
  to where it believes the viewpoint is, so it stops at the viewpoint displaced by minus the
  error it carried into the drive (the drive's own drift is drawn after it, from its metres);
  with ``episodic_drives`` it settles on the cell centre it believes it is on;
* the sensor sits on the **true** pose: range, line of sight and which objects a stop
  observes follow the truth;
* the observation's ``robot_pose`` and ``env.robot_pose`` are the believed pose; the truth
  is ``env.true_robot_pose`` and, per step, ``info["true_pose"]``, ``info["believed_pose"]``,
  ``info["believed_trajectory"]`` and ``info["odometry_error"]`` (keys present only when the
  odometry is noisy: default infos are unchanged).

Randomness: one generator per episode, spawned at reset from the env's ``np_random`` seed
sequence (:meth:`numpy.random.Generator.spawn`: the env's own stream is not advanced, so the
sensor noise and every other draw are those of a noise-free odometry). With both rates 0
(the default) nothing is spawned or drawn and every code path is the one before issue 24.
The table-driven backend refuses a noisy odometry (its drives are tabulated from finitely
many rest poses; drift makes the poses continuous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OdometryConfig:
    """Dead-reckoning drift of the base (default: none, the base knows its pose exactly).

    Attributes:
        translation_noise: standard deviation of the x and of the y drift per metre driven
            (m/m; >= 0). 0.01: about 1 cm of drift in each axis per metre of a drive.
        rotation_noise: standard deviation of the yaw drift per metre driven (rad/m; >= 0).
    """

    translation_noise: float = 0.0
    rotation_noise: float = 0.0

    def __post_init__(self) -> None:
        for name in ("translation_noise", "rotation_noise"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (
                isinstance(v, int | float) and math.isfinite(v) and v >= 0.0
            ):
                raise ValueError(
                    f"OdometryConfig.{name} must be a finite number >= 0 (0: no drift), got {v!r}"
                )

    @property
    def noisy(self) -> bool:
        return self.translation_noise > 0.0 or self.rotation_noise > 0.0


def wrap_yaw(pose: FloatArray) -> FloatArray:
    """(3,) ``pose`` with its yaw wrapped to [-pi, pi)."""
    out = np.asarray(pose, dtype=np.float64).copy()
    out[2] = (out[2] + math.pi) % (2 * math.pi) - math.pi
    return out


class Odometry:
    """The believed pose's error of one episode: ``error = believed - true`` (x, y, yaw).

    Args:
        config: the drift rates (noisy).
        rng: the episode's odometry generator (:func:`episode_odometry`).

    Attributes:
        error: (3,) the error now (yaw not wrapped: the accumulated drift).
        previous: (3,) the error before the last drive.
    """

    def __init__(self, config: OdometryConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.error = np.zeros(3)
        self.previous = np.zeros(3)

    def believed(self, true_pose: FloatArray) -> FloatArray:
        """(3,) the pose the base believes it is at when it is at ``true_pose``."""
        return wrap_yaw(np.asarray(true_pose, dtype=np.float64) + self.error)

    def true_of(self, believed_pose: FloatArray) -> FloatArray:
        """(3,) the true pose of a base that believes it is at ``believed_pose``."""
        return wrap_yaw(np.asarray(believed_pose, dtype=np.float64) - self.error)

    def drift(self, distance: float) -> None:
        """Add one drive's drift: three normal draws scaled by the rates and ``distance``."""
        cfg = self.config
        z = self.rng.standard_normal(3)
        scale = np.array([cfg.translation_noise, cfg.translation_noise, cfg.rotation_noise])
        self.previous = self.error.copy()
        self.error = self.error + scale * float(distance) * z

    def believed_trajectory(self, trajectory: FloatArray, settled: bool) -> FloatArray:
        """(K, 3) what the base believed along the last drive's (K, 3) true ``trajectory``:
        the error grows linearly with the arc length from :attr:`previous` to :attr:`error`
        (``settled``: the last row is the rest pose after the drive, with the full error)."""
        traj = np.asarray(trajectory, dtype=np.float64).reshape(-1, 3)
        ticks = traj[:-1] if settled and len(traj) > 1 else traj
        steps = np.linalg.norm(np.diff(ticks[:, :2], axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        frac = arc / arc[-1] if arc[-1] > 0 else np.ones_like(arc)
        err = self.previous[None, :] + frac[:, None] * (self.error - self.previous)[None, :]
        if len(ticks) < len(traj):
            err = np.vstack([err, self.error[None, :]])
        out = traj + err
        out[:, 2] = (out[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return out


def episode_odometry(config: OdometryConfig, np_random: np.random.Generator) -> Odometry | None:
    """The episode's :class:`Odometry` (``None`` when ``config`` has no drift: nothing drawn,
    nothing spawned), its generator spawned from ``np_random`` (whose stream it leaves as is)."""
    if not config.noisy:
        return None
    try:
        (child,) = np_random.spawn(1)
    except (TypeError, ValueError):  # a bit generator without a seed sequence
        raise ValueError(
            "odometry noise needs the env's np_random to carry a seed sequence "
            "(reset(seed=...) gives one); got a generator without one"
        ) from None
    return Odometry(config, child)


__all__ = ["Odometry", "OdometryConfig", "episode_odometry", "wrap_yaw"]
