"""Options of ``VSGChangeDetection-v0`` (:class:`EnvConfig`, the one source of defaults) and its error."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Literal

from vsg_sim.data.labels import LabelConfig
from vsg_sim.data.scene import SPLITS, Split
from vsg_sim.envs.navigation import NavConfig
from vsg_sim.envs.odometry import OdometryConfig
from vsg_sim.envs.robot import RobotConfig
from vsg_sim.envs.sensing import SensorConfig
from vsg_sim.envs.world import WorldConfig

#: Bounds of coordinates and extents in the observation (m); scans are metres across.
COORD_LIMIT = 1.0e3
#: Bound of the distance driven in one episode (m).
DISTANCE_LIMIT = 1.0e6
#: What an object's driving distance reads when its viewpoint cannot be reached (m).
UNREACHABLE_DISTANCE = 100.0


class EpisodeError(ValueError):
    """An episode cannot be set up as asked (bad scene, pair, n or data set); says how to fix it."""


@dataclass(frozen=True)
class EnvConfig:
    """Every option of :class:`VSGChangeDetectionEnv` (one source of defaults).

    Attributes:
        split: the data set split episodes are drawn from.
        max_objects: padded length of the object arrays and of the action space.
        n: changes to find before the episode terminates; ``None``: all the pair's changes.
        max_steps: step limit (truncation); ``None``: ``max_objects``.
        too_many_objects: ``"error"`` (default) when a scan holds more inspectable objects
            than ``max_objects``; ``"truncate"`` keeps the first ``max_objects`` by instance id.
        unknown_transform: a scan without a transform to the reference (3RScan short-form test
            rescans): ``"error"`` (default), or ``"identity"`` to treat its frame as aligned.
        include_structural: also offer walls, columns, door frames ... as objects to inspect.
        invalid_action: what a masked action (inside the action space but not allowed now:
            a padding row, or an object already visited) does. ``"noop"`` (default): a step
            that drives nowhere and senses nothing (reward ``-invalid_action_penalty``,
            counted against ``max_steps``, ``info["invalid_action"] = True``), so every action
            of the space is accepted, as ``check_env`` and unmasked agents need. ``"raise"``:
            a ``ValueError`` (strict, for planners). Actions outside the space (negative, too
            large, fractional, non-finite, not a number) always raise ``ValueError``.
        invalid_action_penalty: the reward of a no-op step is minus this (m-equivalent;
            >= 0). The default 1.0 keeps "do nothing" from being the best unmasked policy.
        sensing: what is sensed when the base stops. ``"object"`` (default): only the chosen
            object. ``"viewpoint"``: as a camera would, the chosen object and every other not
            yet visited object the sensor observes from there (in range and line of sight);
            each observed object is marked visited, ``info["sensed"]`` lists them all and
            every newly detected change counts towards ``n``.
        scene_id, pair: defaults of the reset options of the same names.
        backdrop: when the data set is a folder whose realised scan holds
            ``mesh.refined.v2.obj`` (real 3RScan), render it behind the objects (slow to build:
            a real mesh has ~100k faces; it is never sensed and never collides).
        cache_size: built episodes (worlds, grids) kept per env for repeated pairs.
        episodic_drives: ``False`` (default): the base starts at rest on a uniformly drawn
            free cell with a uniform yaw, each drive carries the simulation on from where the
            last one stopped, and viewpoints are planned from the pair's first episode's start
            (the env's behaviour before issue 23, which the golden benchmark results pin).
            ``True`` (opt-in): each drive starts from rest at a finite set of poses so that a
            pair's drives and readings are a pure function of (pose, target) and can be
            tabulated: the simulation is reset to the base at rest before each drive, after
            it the base settles on the centre of its cell turned towards the inspected object
            (``info["trajectory"]`` ends with that pose), episodes start on one of the pair's
            ``start_poses`` and viewpoints are planned from the first of them. Required by
            ``backend="tables"`` and the batched env (both force it on).
        start_poses: with ``episodic_drives``: how many start poses each pair has (cells of
            free space and yaws drawn once per pair from its ids,
            :func:`vsg_sim.envs.pair_world.pair_start_poses`); a reset draws one uniformly.
            Finite so that every drive of an episode starts from one of finitely many rest
            poses, which the table-driven backend precomputes. Unused otherwise.
        table_cache_size: pairs whose tables the ``"tables"`` backend keeps (LRU; about
            1-3 MB per pair at the default ``max_objects``, :mod:`vsg_sim.envs.tables`).
        observation: ``"dict"`` (default): a ``Dict`` of padded per-object arrays;
            ``"flat"``: one float32 vector (``M`` rows of per-object features, then globals;
            layout in :mod:`vsg_sim.envs.observation`) for MLP policies.
        odometry: the base's dead-reckoning drift (:class:`~vsg_sim.envs.odometry.OdometryConfig`:
            ``translation_noise`` m and ``rotation_noise`` rad of drift per metre driven;
            default 0: none). With drift the base plans, steers and observes by its believed
            pose while the sensor sits at its true pose (:mod:`vsg_sim.envs.odometry`);
            ``backend="tables"`` refuses it. The sensor's false positive / negative rates are
            ``sensor.false_positive_rate`` and ``sensor.false_negative_rate``.
        world, robot, sensor, nav, labels: the parts' configs.
    """

    split: Split = "test"
    max_objects: int = 96
    n: int | None = None
    max_steps: int | None = None
    too_many_objects: Literal["error", "truncate"] = "error"
    unknown_transform: Literal["error", "identity"] = "error"
    include_structural: bool = False
    invalid_action: Literal["raise", "noop"] = "noop"
    invalid_action_penalty: float = 1.0
    sensing: Literal["object", "viewpoint"] = "object"
    scene_id: str | None = None
    pair: tuple[str, str] | None = None
    backdrop: bool = False
    cache_size: int = 8
    episodic_drives: bool = False
    start_poses: int = 8
    table_cache_size: int = 64
    observation: Literal["dict", "flat"] = "dict"
    world: WorldConfig = field(default_factory=WorldConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    nav: NavConfig = field(default_factory=NavConfig)
    labels: LabelConfig = field(default_factory=LabelConfig)

    def __post_init__(self) -> None:
        if self.split not in SPLITS:
            raise ValueError(f"EnvConfig.split must be one of {SPLITS}, got {self.split!r}")
        if not (isinstance(self.max_objects, int) and self.max_objects >= 1):
            raise ValueError(f"EnvConfig.max_objects must be an int >= 1, got {self.max_objects!r}")
        if self.n is not None and not (isinstance(self.n, int) and self.n >= 1):
            raise ValueError(f"EnvConfig.n must be None or an int >= 1, got {self.n!r}")
        if self.max_steps is not None and not (
            isinstance(self.max_steps, int) and self.max_steps >= 1
        ):
            raise ValueError(
                f"EnvConfig.max_steps must be None or an int >= 1, got {self.max_steps!r}"
            )
        if self.too_many_objects not in ("error", "truncate"):
            raise ValueError(
                f"EnvConfig.too_many_objects must be 'error' or 'truncate', got {self.too_many_objects!r}"
            )
        if self.unknown_transform not in ("error", "identity"):
            raise ValueError(
                f"EnvConfig.unknown_transform must be 'error' or 'identity', got {self.unknown_transform!r}"
            )
        if self.invalid_action not in ("raise", "noop"):
            raise ValueError(
                f"EnvConfig.invalid_action must be 'raise' or 'noop', got {self.invalid_action!r}"
            )
        if not (
            isinstance(self.invalid_action_penalty, int | float)
            and math.isfinite(self.invalid_action_penalty)
            and self.invalid_action_penalty >= 0
        ):
            raise ValueError(
                "EnvConfig.invalid_action_penalty must be a finite number >= 0, "
                f"got {self.invalid_action_penalty!r}"
            )
        if self.observation not in ("dict", "flat"):
            raise ValueError(
                f"EnvConfig.observation must be 'dict' or 'flat', got {self.observation!r}"
            )
        if self.sensing not in ("object", "viewpoint"):
            raise ValueError(
                f"EnvConfig.sensing must be 'object' or 'viewpoint', got {self.sensing!r}"
            )
        if self.pair is not None and not (
            len(self.pair) == 2 and all(isinstance(p, str) for p in self.pair)
        ):
            raise ValueError(f"EnvConfig.pair must be (prior_id, realised_id), got {self.pair!r}")
        if not (isinstance(self.cache_size, int) and self.cache_size >= 0):
            raise ValueError(f"EnvConfig.cache_size must be an int >= 0, got {self.cache_size!r}")
        if not isinstance(self.episodic_drives, bool):
            raise ValueError(
                f"EnvConfig.episodic_drives must be a bool, got {self.episodic_drives!r}"
            )
        for name in ("start_poses", "table_cache_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, int) and v >= 1):
                raise ValueError(f"EnvConfig.{name} must be an int >= 1, got {v!r}")
        for name, kind in (("sensor", SensorConfig), ("odometry", OdometryConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(
                    f"EnvConfig.{name} must be of type {kind.__name__}, got {getattr(self, name)!r}"
                )
        if abs(self.sensor.epsilon - self.labels.epsilon) > 1e-12:
            raise ValueError(
                f"EnvConfig: sensor epsilon {self.sensor.epsilon} differs from the labels' "
                f"epsilon {self.labels.epsilon}; set both to the same value"
            )

    @property
    def step_limit(self) -> int:
        """Steps before truncation: ``max_steps``, or ``max_objects`` when it is ``None``."""
        return self.max_steps if self.max_steps is not None else self.max_objects

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON values (nested dicts for the parts' configs); :meth:`from_dict` inverts it.

        Pass this (not the dataclass) as ``config=`` to ``gymnasium.make`` when the spec must
        survive ``EnvSpec.to_json``.
        """
        out: dict[str, Any] = _plain(self)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EnvConfig:
        """An :class:`EnvConfig` from :meth:`to_dict`'s output (or any subset of its keys)."""
        return _from_plain(cls, data, "EnvConfig")


def _plain(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def _from_plain(cls: Any, data: Mapping[str, Any], where: str) -> Any:
    """Rebuild dataclass ``cls`` from plain values: nested dicts become the parts' configs,
    lists become tuples where the default is a tuple (JSON has no tuples)."""
    if not isinstance(data, Mapping):
        raise TypeError(f"{where} must be a mapping of option names, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    bad = sorted(set(data) - set(known))
    if bad:
        raise TypeError(f"unknown {where} options {bad}; known: {sorted(known)}")
    defaults = cls()
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        current = getattr(defaults, name)
        if is_dataclass(current) and isinstance(value, Mapping):
            kwargs[name] = _from_plain(type(current), value, f"{where}.{name}")
        elif isinstance(value, list) and (isinstance(current, tuple) or name == "pair"):
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


__all__ = [
    "COORD_LIMIT",
    "DISTANCE_LIMIT",
    "UNREACHABLE_DISTANCE",
    "EnvConfig",
    "EpisodeError",
]
