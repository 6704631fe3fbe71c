"""The Gymnasium environment ``VSGChangeDetection-v0``: find changes in a scene that moved on.

This module is the task (reset, step, reward, termination, masks, render). The parts live
beside it: :mod:`vsg_sim.envs.config` (options), :mod:`vsg_sim.envs.episodes` (data set, pairs, ground truth),
:mod:`vsg_sim.envs.pair_world` (the simulated pair and its physics queries), :mod:`vsg_sim.envs.observation`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from vsg_sim.data.scene import Dataset, Scan, Scene
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.envs.actions import InvalidActionError, parse_action
from vsg_sim.envs.config import COORD_LIMIT, DISTANCE_LIMIT, EnvConfig, EpisodeError
from vsg_sim.envs.env_args import (
    BACKENDS,
    changes_required,
    check_backend,
    check_render_mode,
    check_reset_options,
    check_variability,
    masked_reason,
    resolve_config,
)
from vsg_sim.envs.episodes import EpisodeSource, default_dataset_root, pair_transform
from vsg_sim.envs.observation import EpisodeObjects, ObservationBuilder, VariabilitySource
from vsg_sim.envs.odometry import Odometry, episode_odometry
from vsg_sim.envs.pair_world import PairWorld
from vsg_sim.envs.predictions import ScanPredictions, predicted_probabilities
from vsg_sim.envs.rendering import TopDownRenderer
from vsg_sim.envs.robot import DriveResult
from vsg_sim.envs.sensing import Reading, apply_noise
from vsg_sim.envs.step_info import EpisodeTally, inspection_info, noop_info, odometry_info
from vsg_sim.envs.tables import PairTables, TableCache, build_tables

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

ENV_ID = "VSGChangeDetection-v0"


class VSGChangeDetectionEnv(gym.Env[Any, np.int64]):
    """Active change detection with a mobile base in a MuJoCo replica of a 3RScan scene.

    ## Description

    A robot holds the map of a previous visit of a room: the **prior** scan's scene graph
    (objects with classes, oriented boxes and states). Since then the room has changed: the
    **realised** scan, another scan of the same scene, is what is simulated in MuJoCo (both are
    put in the prior scan's frame with the 3RScan transforms). The robot chooses which object of
    its map to inspect next; the base drives there, and a change sensor with limited range and
    line of sight (``mj_multiRay``) reports whether the object is still there, moved, or changed
    state. The task is to find ``n`` changes while driving as little as possible. With
    ``sensing="viewpoint"`` the sensor acts like a camera: once the base stops, every object it
    observes from there is sensed, not only the chosen one (``info["sensed"]``).

    ## Action Space

    ``Discrete(max_objects)``: the index of the prior object to inspect next (object ``i`` is the
    ``i``-th inspectable object of the prior scan in instance-id order, see ``object_ids``).
    Every action of the space is accepted: a masked one (a padding row, an object already
    visited) is a no-op step by default (``invalid_action="noop"``; ``"raise"`` makes it a
    ``ValueError``). The mask of the allowed actions is ``info["action_mask"]`` (int8, after
    every reset and step) and :meth:`action_masks` (bool; sb3-contrib's name). Anything outside
    the space (fractional, non-finite, negative, too large) raises
    :class:`~vsg_sim.envs.actions.InvalidActionError` (a ``ValueError``).

    ## Observation Space

    ``observation="dict"`` (default): a ``Dict`` of arrays padded to ``max_objects`` rows:
    prior boxes (``centroids``, ``extents``), ``class_ids`` (``MultiDiscrete``), the masks
    ``valid``, ``visited``, ``observed``, ``detected``, ``object_distances`` (driving distance
    from the robot's last stop to each object's viewpoint, on the prior map),
    ``changes_to_find``, ``robot_pose``, ``distance`` driven, and ``variability`` (the predicted
    (M, 3) change probabilities) when predictions are given (``gymnasium.make`` gives the shipped
    model's). ``observation="flat"``: one float32 vector of per-object features for MLP
    policies. Shapes, bounds and the flat layout: :mod:`vsg_sim.envs.observation`.

    The full prior scene graph (relationships, attributes, states) is reachable for planners
    through ``env.unwrapped``: ``prior_scan``, ``scene``, ``object_ids``,
    :meth:`distance_matrix` and :meth:`viewpoints`.

    ## Rewards

    Minus the metres the base actually drove in simulation during the step, minus
    ``invalid_action_penalty`` (default 1) for a no-op step:
    ``reward == -(info["distance"] + info["penalty"])``.

    ## Starting State

    A (prior, realised) pair is drawn uniformly (scene, then ordered pair of its scans) from the
    split, among pairs with at least ``n`` changes (at least one when ``n`` is ``None``) and
    room for the base (a few tiny, cluttered synthetic rooms have no free cell for it). The base
    starts at rest on a uniformly drawn free cell with a uniform yaw (with
    ``episodic_drives=True``: on one of the pair's ``start_poses`` start poses, free cells and
    yaws drawn once per pair from its ids, drawn uniformly). All randomness comes from
    ``self.np_random``.

    ## Episode End

    Terminated when ``n`` true changes have been detected (false detections do not count).
    Truncated when every object was visited, or after ``max_steps`` steps (default
    ``max_objects``; the registered spec also sets ``max_episode_steps=96``). A step after the
    end raises ``RuntimeError`` until :meth:`reset`.

    ## Arguments

    ``gymnasium.make("VSGChangeDetection-v0", dataset=None, config=None, render_mode=None,
    scan_transforms=None, variability="default", **overrides)``: ``dataset`` is a
    :class:`~vsg_sim.data.scene.Dataset` or a 3RScan-format folder (default: the embedded
    synthetic data set); ``config`` an :class:`EnvConfig` or its ``to_dict()`` (JSON-safe, so
    ``env.spec.to_json()`` round trips); ``overrides`` replace its top-level fields (``n=3``,
    ``max_objects=32``, ``observation="flat"`` ...); ``variability`` a checkpoint path,
    ``"default"`` (the shipped DeltaVSG) or ``None`` (no predictions; the registered factory
    :func:`vsg_sim.rl.factory.make_env` turns it into arrays, the env itself is model-free and
    takes a :class:`~vsg_sim.envs.observation.VariabilitySource`). ``reset(options=...)`` accepts
    ``dataset_root``, ``scene_id``, ``pair=(prior_id, realised_id)`` and ``n``.
    ``render_mode="rgb_array"`` renders a top-down image (headless: ``MUJOCO_GL=egl``).
    ``backend="mujoco"`` (default: the reference, renders and records, and the faster on
    pairs seen once) or ``"tables"`` (every drive and reading of a pair precomputed once,
    0.3-1.5 s, then lookups: for many episodes on the same pairs; no rendering, a
    ``render_mode`` with it is a ``ValueError``). ``EnvConfig.episodic_drives`` (default
    ``False``: the drives carry the simulation on, as always) makes each drive start from
    rest at one of finitely many poses so that drives and readings can be tabulated; the
    tables backend forces it on (an explicit ``episodic_drives=False`` with it is a
    ``ValueError``), and with it both backends give identical episodes
    (:mod:`vsg_sim.envs.tables`).
    ``gymnasium.make_vec(..., num_envs)`` gives a vector env with ``action_masks()``
    (:mod:`vsg_sim.envs.vector`).

    ## Version History

    * v0 (issue 24, default episodes unchanged): opt-in odometry drift
      (``EnvConfig.odometry``; the sensor at the true pose, ``robot_pose`` the believed one).
    * v0 (issue 23, default episodes unchanged): opt-in ``episodic_drives`` (drives start
      and end at rest poses, ``start_poses`` start poses per pair); ``backend="tables"``;
      ``make_vec`` gives the batched env.
    * v0 (revised, same id): every action of the space is accepted (masked ones are no-op
      steps with a small penalty; ``invalid_action="raise"`` keeps the strict behaviour),
      ``info["action_mask"]``, masks never all False, a step after the end raises, actions
      outside the space raise ``InvalidActionError``; observation with ``object_distances``,
      ``variability``, ``changes_to_find``, ``class_ids`` as ``MultiDiscrete`` and a flat
      variant; ``max_episode_steps=96``; ``sensing="viewpoint"``; a vector entry point.
    * v0: initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        dataset: Dataset | str | Path | None = None,
        config: EnvConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        scan_transforms: Mapping[str, FloatArray] | None = None,
        taxonomy: Taxonomy | None = None,
        variability: VariabilitySource | None = None,
        backend: str = "mujoco",
        **overrides: Any,
    ) -> None:
        check_backend(backend, render_mode)
        config = resolve_config(config, overrides, backend)
        check_render_mode(render_mode, self.metadata["render_modes"])
        check_variability(variability)
        self.config = config
        self.backend = backend
        self.render_mode = render_mode
        self.taxonomy = taxonomy or default_taxonomy()
        self._source = EpisodeSource(dataset, config, self.taxonomy, scan_transforms)
        self._variability_source = variability
        self._variability_cache: dict[str, ScanPredictions] = {}
        self._observations = ObservationBuilder(config, self.taxonomy, variability is not None)
        m = config.max_objects
        self.observation_space = self._observations.space
        self.action_space = spaces.Discrete(m)
        self._layout: PairWorld | None = None  # mujoco backend: the simulated pair
        self._tables: PairTables | None = None  # tables backend: the pair's tables
        self._table_cache = TableCache(config.table_cache_size)
        self._objects: EpisodeObjects | None = None
        self._start = 0  # which start pose of the pair
        self._state = 0  # tables backend: the rest pose's state
        self._pose = np.zeros(3)  # (3,) the pose the base believes it is at (rest when episodic)
        self._true_pose = self._pose  # (3,) where it is: the same but for odometry drift
        self._odometry: Odometry | None = None  # this episode's drift (None: no noise)
        self._plan_xy = np.zeros(2)  # mujoco backend: where viewpoints are planned from
        self._renderer = TopDownRenderer()
        self._n_required = 0
        self._objects_of: PairWorld | PairTables | None = None
        self._variability: FloatArray | None = None  # (N, 3) predictions for this episode
        self._start_xy = np.zeros(2)
        self._clear_progress()

    def _clear_progress(self) -> None:
        """An episode's progress back to none: masks, counters, the robot at node 0."""
        m = self.config.max_objects
        self._visited = np.zeros(m, dtype=bool)
        self._observed = np.zeros(m, dtype=bool)
        self._detected = np.zeros(m, dtype=bool)
        self._steps = 0
        self._total_distance = 0.0
        self._sim_steps = 0
        self._found = 0
        self._false = 0
        self._done = False
        self._node = 0  # the robot's node in distance_matrix(): 0 start, k + 1 object k
        self._distances: FloatArray | None = None  # this episode's (N + 1, N + 1) matrix
        self._cells: NDArray[np.int64] | None = None  # (N + 1,) grid cells of the nodes

    # -- data -----------------------------------------------------------------------------------
    @property
    def dataset(self) -> Dataset:
        """The data set episodes come from (loaded on first use)."""
        return self._source.dataset

    def true_changes(
        self, scene: Scene, prior_id: str, realised_id: str
    ) -> tuple[NDArray[np.int64], BoolArray]:
        """Inspectable prior rows and whether each truly changed (any defined label; cached).

        Ground truth: for benchmarks and oracles choosing pairs, never for planners."""
        return self._source.true_changes(scene, prior_id, realised_id)

    # -- gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        options = check_reset_options(options)
        if options.get("dataset_root") is not None:
            self._source.set_root(options["dataset_root"])
            self._variability_cache.clear()
        need = changes_required(options.get("n", self.config.n))
        self._choose_pair(options, need)
        pair = self._pair()
        self._n_required = int(pair.true_changed.sum()) if need is None else need
        if not self.config.episodic_drives:
            self._place_base_on_random_cell()
        else:
            self._place_base_at_start_pose()
        self._true_pose = self._pose  # the drift starts at zero
        self._odometry = episode_odometry(self.config.odometry, self.np_random)
        self._clear_progress()
        self._variability = self._predicted(pair.scene, pair.prior_id, pair.object_ids)
        info = {
            "scene_id": pair.scene.scene_id,
            "prior_id": pair.prior_id,
            "realised_id": pair.realised_id,
            "num_objects": len(pair.object_ids),
            "n_required": self._n_required,
            "num_changes": int(pair.true_changed.sum()),
            "action_mask": self.action_masks().astype(np.int8),
        }
        return self._obs(), info

    def _choose_pair(self, options: Mapping[str, Any], need: int | None) -> None:
        """Draw the episode's pair (``options``' scene or pair if given, with ``need`` changes)
        on this env's backend: its tables, or its simulated world."""
        if self.backend == "tables":
            tables = self._source.choose(options, need, self.np_random, self._tables_for)
            self._tables, self._layout = tables, None
            self._objects = tables.objects
        else:
            layout = self._source.choose(options, need, self.np_random, self._source.world_for)
            self._layout, self._tables = layout, None
            if self._objects is None or self._objects_of is not layout:
                self._objects = EpisodeObjects.of(layout)
        self._objects_of = self._tables if self._tables is not None else self._layout

    def _place_base_on_random_cell(self) -> None:
        """The default start: reset the simulation, put the base on a random free cell."""
        layout = self._require_layout()
        w = layout.world
        mujoco.mj_resetData(w.model, w.data)
        cell = int(layout.start_cells[int(self.np_random.integers(len(layout.start_cells)))])
        xy = layout.real_planner.cell_xy(cell)
        yaw = float(self.np_random.uniform(-math.pi, math.pi))
        layout.base.set_pose(np.array([xy[0], xy[1], yaw]))
        self._start = 0
        self._start_xy = xy.copy()
        self._plan_xy = self._start_xy
        self._pose = layout.base.pose()

    def _place_base_at_start_pose(self) -> None:
        """Episodic drives: the base starts at rest on one of the pair's start poses."""
        if self._tables is not None:
            self._start = int(self.np_random.integers(self._tables.num_starts))
            self._state = self._start
            self._pose = self._tables.poses[self._start].copy()
        else:
            layout = self._require_layout()
            self._start = int(self.np_random.integers(len(layout.start_poses)))
            self._state = self._start
            self._pose = layout.start_poses[self._start].copy()
            layout.rest(self._pose)
            self._plan_xy = layout.plan_xy()
        self._start_xy = self._pose[:2].copy()

    def _tables_for(self, scene: Scene, prior_id: str, realised_id: str) -> PairTables:
        """The pair's tables, from this env's cache or built from a fresh world (not kept)."""
        return self._table_cache.get(
            (scene.scene_id, prior_id, realised_id),
            lambda: build_tables(self._source.build(scene, prior_id, realised_id), self.config),
        )

    def _pair(self) -> PairWorld | PairTables:
        """What the episode runs on (either backend): ids, ground truth, the scene."""
        pair = self._tables if self._tables is not None else self._layout
        if pair is None:
            raise RuntimeError("call reset() before using the environment")
        return pair

    def _move(self, k: int) -> tuple[DriveResult, FloatArray]:
        """Drive to inspect object ``k`` (either backend; with ``episodic_drives`` from the
        current rest pose, else on from where the base is).

        Returns the drive (its trajectory with ``episodic_drives``: (K + 2, 3), ending with
        the rest pose) and (3,) the pose after."""
        if self._tables is not None:
            drive = self._tables.drive(self._state, k)
            self._state = int(self._tables.next_state[self._state, k])
            return drive, self._tables.poses[self._state].copy()
        layout = self._require_layout()
        if not self.config.episodic_drives:  # the default: drive on from where the base is
            xy = layout.inspection_xy(k, self._start_xy, self.config)
            return layout.drive_to(xy, self._odometry), layout.base.pose()
        return layout.move(self._true_pose, k, self.config, self._odometry)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        pair = self._pair()
        if self._done:
            raise RuntimeError(
                "step() after the episode ended (terminated or truncated): call reset() first"
            )
        k = parse_action(action, self.config.max_objects)
        masked = masked_reason(k, pair.object_ids, self._visited)
        if masked is not None:
            if self.config.invalid_action == "raise":
                raise InvalidActionError(masked)
            return self._noop_step(action)
        start = self._pose.copy()
        drive, self._true_pose = self._move(k)
        odometry = self._odometry  # the observation and planners get the believed pose
        self._pose = self._true_pose if odometry is None else odometry.believed(self._true_pose)
        sensed = self._sense(k)
        for j, r in sensed:
            # viewpoint sensing: what the camera saw counts as inspected (masked from now on)
            self._visited[j] = self._visited[j] or j == k or r.observed
            self._observed[j] = self._observed[j] or r.observed
            if r.changed and not self._detected[j]:
                self._detected[j] = True
                if pair.true_changed[j]:
                    self._found += 1
                else:
                    self._false += 1
        self._steps += 1
        self._node = k + 1
        self._total_distance += drive.distance
        self._sim_steps += drive.sim_steps
        terminated, truncated = self._episode_end()
        info = inspection_info(
            self._tally(), drive, int(pair.object_ids[k]), tuple(sensed), start_pose=start
        )
        if odometry is not None:
            info.update(
                odometry_info(odometry, drive, self._true_pose, self.config.episodic_drives)
            )
        return self._obs(), -drive.distance, terminated, truncated, info

    def _sense(self, k: int) -> list[tuple[int, Reading]]:
        """Readings from where the base stopped: the target ``k`` first; with
        ``sensing="viewpoint"`` also every other not yet visited object the sensor observes
        (in range and line of sight), in index order (the noise draws follow that order)."""
        n = self._pair().num_objects
        order = [k]
        if self.config.sensing == "viewpoint":
            order += [int(j) for j in np.flatnonzero(~self._visited[:n]) if int(j) != k]
        out = []
        for j in order:
            r = apply_noise(self._read(j), self.config.sensor, self.np_random)
            if j == k or r.observed:
                out.append((j, r))
        return out

    def _read(self, j: int) -> Reading:
        """The noise-free reading of object ``j`` from where the base is."""
        if self._tables is not None:
            return self._tables.reading(self._state, j)
        layout = self._require_layout()
        if not self.config.episodic_drives:  # the default: the sensor site where the base is
            return layout.sensor.read(layout.base.sensor_origin(), int(layout.prior_rows[j]))
        return layout.sensor.read(layout.sensor_origin(self._true_pose), int(layout.prior_rows[j]))

    def _episode_end(self) -> tuple[bool, bool]:
        n_obj = self._pair().num_objects
        terminated = self._found >= self._n_required
        truncated = not terminated and (
            bool(self._visited[:n_obj].all()) or self._steps >= self.config.step_limit
        )
        self._done = terminated or truncated
        return terminated, truncated

    def _noop_step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """A masked action under ``invalid_action="noop"``: nothing moves, nothing is sensed."""
        self._steps += 1
        terminated, truncated = self._episode_end()
        penalty = float(self.config.invalid_action_penalty)
        info = noop_info(self._tally(), action, penalty, self._pose)
        return self._obs(), -penalty, terminated, truncated, info

    def _tally(self) -> EpisodeTally:
        """The episode's totals now (after the step's bookkeeping), for ``info``."""
        return EpisodeTally(
            total_distance=self._total_distance,
            changes_found=self._found,
            false_detections=self._false,
            n_required=self._n_required,
            total_sim_steps=self._sim_steps,
            action_mask=self.action_masks().astype(np.int8),
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return self._renderer.render(self._require_layout().world, self.config.world.render_size)

    def close(self) -> None:
        self._renderer.close()
        super().close()

    def action_masks(self) -> BoolArray:
        """(max_objects,) bool: the actions that inspect an object now (valid, not visited).

        Never all False: once the episode has ended, every object row is True (a vector env's
        autoreset spends the next action on ``reset`` and ignores it; masking libraries need
        one allowed action to build their distribution)."""
        mask = np.zeros(self.config.max_objects, dtype=bool)
        mask[: self._pair().num_objects] = True
        if self._done:
            return mask
        return mask & ~self._visited

    # -- for planners ---------------------------------------------------------------------------
    @property
    def scene(self) -> Scene:
        return self._pair().scene

    @property
    def prior_scan(self) -> Scan:
        """The prior scene graph (what the robot believes), in its own (= the world's) frame."""
        pair = self._pair()
        return pair.scene.scan(pair.prior_id)

    @property
    def object_ids(self) -> NDArray[np.int64]:
        """(N,) instance ids of the inspectable prior objects; action ``i`` inspects ``object_ids[i]``."""
        return self._pair().object_ids.copy()

    @property
    def robot_pose(self) -> FloatArray:
        """(3,) x, y, yaw of the base (at rest between steps), as it believes (odometry)."""
        self._pair()
        return self._pose.copy()

    @property
    def true_robot_pose(self) -> FloatArray:
        """(3,) where the base truly is (ground truth: ``robot_pose`` but for odometry drift)."""
        self._pair()
        return self._true_pose.copy()

    @property
    def variability(self) -> FloatArray | None:
        """(N, 3) the predicted change probabilities of this episode's objects, or None."""
        return None if self._variability is None else self._variability.copy()

    def detectable_changes(self) -> BoolArray:
        """(N,) ground truth for benchmarks and oracles, never for planners: object ``i`` truly
        changed AND the noiseless sensor placed at its viewpoint reports the change.

        Changes that no viewpoint can see (inside a cabinet, behind furniture) are not
        detectable by any planner; a benchmark counts only these as the trial's changes.
        """
        if self._tables is not None:
            return self._tables.detectable[self._start].copy()
        return self._require_layout().detectable_changes(self._start_xy, self._plan_xy, self.config)

    def viewpoints(self) -> FloatArray:
        """(N, 2) the x, y each object is inspected from (planned on the prior map)."""
        if self._tables is not None:
            return self._tables.viewpoints.copy()
        layout = self._require_layout()
        out = np.zeros((layout.num_objects, 2))
        for k in range(layout.num_objects):
            out[k] = layout.inspection_xy(k, self._plan_xy, self.config)
        return out

    def line_of_sight(self) -> NDArray[np.int64]:
        """(N,) probe points of each object in line of sight from its viewpoint on the prior
        map (0: none): the robot's own forecast of how well it will sense each object, from
        the prior map alone (no ground truth; :class:`~vsg_sim.planners.adaptive.
        SightedAdaptivePlanner` reads it)."""
        if self._tables is not None:
            return self._tables.line_of_sight.copy()
        return self._require_layout().line_of_sight(self._plan_xy, self.config)

    def distance_matrix(self) -> FloatArray:
        """(N + 1, N + 1) driving distances on the prior map; row/column 0 is the start pose.

        Entries are grid shortest paths (8-connected Dijkstra): planners' costs. The distances
        the base actually drives (``info["distance"]``) follow the realised world and a smoothed
        path, so they are usually a little shorter, and longer where furniture moved in the way.
        """
        return self._distance_matrix().copy()

    # -- internals ------------------------------------------------------------------------------
    def _require_layout(self) -> PairWorld:
        if self._layout is None:
            if self._tables is not None:
                raise RuntimeError(
                    "the tables backend keeps no MuJoCo world: use backend='mujoco' for this"
                )
            raise RuntimeError("call reset() before using the environment")
        return self._layout

    def _distance_matrix(self) -> FloatArray:
        if self._distances is None:
            if self._tables is not None:
                self._distances = self._tables.distance_matrix(self._start)
            else:
                layout = self._require_layout()
                cells = layout.node_cells(self._start_xy, self._plan_xy, self.config)
                self._distances = layout.prior_planner.distance_matrix(cells)
        return self._distances

    def _node_distances(self, node: int) -> FloatArray:
        """(N,) distances from node ``node`` to every viewpoint: one Dijkstra row (cached per
        cell), not the whole matrix, unless a planner asked for the matrix already."""
        if self._distances is not None:
            return self._distances[node, 1:]
        if self._tables is not None:
            row: FloatArray = self._tables.node_rows[self._start, node, 1:]
            return row
        layout = self._require_layout()
        if self._cells is None:
            self._cells = layout.node_cells(self._start_xy, self._plan_xy, self.config)
        cells = self._cells
        out: FloatArray = layout.prior_planner.from_goal(int(cells[node]))[0][cells[1:]]
        return out

    def forget_predictions(self) -> None:
        """Ask the variability source again at the next reset (a source whose answer changes
        over time, e.g. a long-term belief between visits)."""
        self._variability_cache.clear()

    def _predicted(
        self, scene: Scene, key: str, object_ids: NDArray[np.int64]
    ) -> FloatArray | None:
        """(N, 3) predictions for prior scan ``key``'s objects ``object_ids`` (cached per scan)."""
        return predicted_probabilities(
            self._variability_source, self._variability_cache, scene, key, object_ids
        )

    def _obs(self) -> Any:
        assert self._objects is not None  # set by reset
        return self._observations.build(
            self._objects,
            self._visited,
            self._observed,
            self._detected,
            self._node_distances(self._node),
            self._n_required - self._found,
            self._total_distance,
            self._variability,
            self._pose,
        )


__all__ = [
    "BACKENDS",
    "COORD_LIMIT",
    "DISTANCE_LIMIT",
    "ENV_ID",
    "EnvConfig",
    "EpisodeError",
    "InvalidActionError",
    "Reading",
    "VSGChangeDetectionEnv",
    "default_dataset_root",
    "pair_transform",
]
