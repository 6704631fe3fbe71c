"""One (prior, realised) scan pair built as a simulated world, and its physics queries.

dm_control's split: this module answers *where* (viewpoints, reachable goals, driving along a
path, what the sensor sees from a point); :mod:`vsg_sim.envs.change_detection` decides *what it means*
(reward, termination, what counts as found). A :class:`PairWorld` is built once per pair and
reused by the env's episode cache when the pair comes again.

Two ways to drive. The default (:meth:`PairWorld.drive_to`): the base drives on from wherever
the last drive left it, the simulation state carried over. With
``EnvConfig.episodic_drives`` (:meth:`PairWorld.move`): every drive starts from a *rest pose*
and ends in one: the simulation is reset to the base at rest there, the base drives, then it
settles on the centre of the cell it stopped in, turned towards the object it inspects. A
drive is then a function of (rest pose, target) alone, never of the episode's history: what
makes the table-driven backend (:mod:`vsg_sim.envs.tables`) exact. Its start poses are
finitely many per pair (:func:`pair_start_poses`) and its viewpoints are planned from the
first of them (:meth:`PairWorld.plan_xy`).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
import trimesh
from numpy.typing import NDArray

from vsg_sim.data.scene import Scene
from vsg_sim.envs.config import EnvConfig, EpisodeError
from vsg_sim.envs.navigation import GridPlanner, Viewpoint, build_grid, find_viewpoint
from vsg_sim.envs.odometry import Odometry
from vsg_sim.envs.robot import Base, DriveResult
from vsg_sim.envs.sensing import ChangeSensor, RayCaster
from vsg_sim.envs.world import (
    Placement,
    RoomBounds,
    World,
    as_boxes,
    build_world,
    place_objects,
    transform_objects,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass
class PairWorld:
    """Everything built for one (prior, realised) pair; reused when the pair comes again."""

    scene: Scene
    prior_id: str
    realised_id: str
    object_ids: NDArray[np.int64]  # (N,) inspectable prior objects
    prior_rows: NDArray[np.int64]  # (N,) their rows in ``prior``
    true_changed: BoolArray  # (N,) ground truth: any defined label positive
    prior: Placement
    bounds: RoomBounds
    world: World  # the realised world with the base
    base: Base
    sensor: ChangeSensor
    belief_caster: RayCaster  # line of sight on the prior map
    prior_planner: GridPlanner
    real_planner: GridPlanner
    start_cells: NDArray[np.int64]  # free in both grids, in the realised grid's largest component
    start_poses: FloatArray  # (S, 3) x, y, yaw: the start poses of episodic drives
    viewpoints: dict[int, Viewpoint | None] = field(default_factory=dict)

    @property
    def num_objects(self) -> int:
        return len(self.object_ids)

    # -- viewpoints (planned on the prior map) ---------------------------------------------------
    def plan_xy(self) -> FloatArray:
        """(2,) where episodic drives plan viewpoints from: the pair's first start pose (the
        same whichever episode asks first)."""
        out: FloatArray = self.start_poses[0, :2].copy()
        return out

    def viewpoint(self, k: int, start_xy: FloatArray, config: EnvConfig) -> Viewpoint | None:
        """Object ``k``'s viewpoint on the prior map, in the component of ``start_xy`` (cached
        per pair: the first episode's start decides the component; episodic drives pass
        :meth:`plan_xy`)."""
        if k not in self.viewpoints:
            planner = self.prior_planner
            sc = planner.grid.index(*planner.grid.cell_of(start_xy))
            comp = int(planner.labels[sc])
            if comp < 0:
                comp = planner.largest_component()
            self.viewpoints[k] = find_viewpoint(
                planner,
                self.belief_caster,
                int(self.prior_rows[k]),
                config.robot.sensor_height,
                self.bounds.floor_z,
                config.sensor.range,
                config.nav,
                comp,
            )
        return self.viewpoints[k]

    def inspection_xy(self, k: int, start_xy: FloatArray, config: EnvConfig) -> FloatArray:
        """(2,) where the base goes to inspect object ``k``: its viewpoint, else its centre."""
        vp = self.viewpoint(k, start_xy, config)
        return vp.xy if vp is not None else self.prior.centroids[self.prior_rows[k], :2]

    def line_of_sight(self, plan_xy: FloatArray, config: EnvConfig) -> NDArray[np.int64]:
        """(N,) probe points of each object in line of sight from its viewpoint ON THE PRIOR
        MAP (0 where no viewpoint sees any, or none is reachable): what the robot can tell of
        its own sensing before it drives, without the realised world."""
        out = np.zeros(self.num_objects, dtype=np.int64)
        for k in range(self.num_objects):
            vp = self.viewpoint(k, plan_xy, config)
            out[k] = 0 if vp is None else max(int(vp.visible), 0)
        return out

    def node_cells(
        self, start_xy: FloatArray, plan_xy: FloatArray, config: EnvConfig
    ) -> NDArray[np.int64]:
        """(N + 1,) prior-grid cells of the planning nodes: the start ``start_xy``, then each
        object's viewpoint (planned from ``plan_xy``; the start's cell where an object has
        none)."""
        planner = self.prior_planner
        start = planner.grid.index(*planner.grid.cell_of(start_xy))
        cells = [start]
        for k in range(self.num_objects):
            vp = self.viewpoint(k, plan_xy, config)
            cells.append(vp.cell if vp is not None else start)
        return np.array(cells, dtype=np.int64)

    def sensor_origin(self, pose: FloatArray) -> FloatArray:
        """(3,) where the sensor is when the base rests at (3,) ``pose``."""
        height = float(self.world.model.site_pos[self.base.site_id, 2]) + float(
            self.world.model.body_pos[self.base.body_id, 2]
        )
        return np.array([float(pose[0]), float(pose[1]), height])

    def detectable_changes(
        self, start_xy: FloatArray, plan_xy: FloatArray, config: EnvConfig
    ) -> BoolArray:
        """(N,) object truly changed AND the noise-free sensor at the cell the base reaches
        for its viewpoint (planned from ``plan_xy``) from ``start_xy`` reports the change
        (ground truth, for benchmarks and oracles)."""
        out = np.zeros(self.num_objects, dtype=bool)
        for k in np.flatnonzero(self.true_changed):
            xy = self.inspection_xy(int(k), plan_xy, config)
            # where the base really gets to: moved furniture may wall off the viewpoint
            goal = self.reachable_goal(start_xy, xy)
            if goal is None:
                continue
            cell_xy = self.real_planner.cell_xy(goal)
            origin = self.sensor_origin(np.array([cell_xy[0], cell_xy[1], 0.0]))
            out[k] = self.sensor.read(origin, int(self.prior_rows[k])).true_changed
        return out

    # -- driving (on the realised grid: the base's local obstacle view) --------------------------
    def reachable_goal(self, here: FloatArray, goal_xy: FloatArray) -> int | None:
        """The realised-grid cell the base drives to for ``goal_xy``: the goal itself, or the
        nearest free cell of the component the base is in (``None``: nowhere to go)."""
        planner = self.real_planner
        hr, hc = planner.grid.cell_of(here)
        comp = int(planner.labels[planner.grid.index(hr, hc)])
        if comp < 0:
            near = planner.nearest_free(here)
            comp = int(planner.labels[near]) if near is not None else -1
        if comp < 0:
            return None
        r, c = planner.grid.cell_of(goal_xy)
        goal = planner.grid.index(r, c)
        if int(planner.labels[goal]) != comp:
            near = planner.nearest_free(goal_xy, comp)
            if near is None:
                return None
            goal = near
        return int(goal)

    def drive_to(self, goal_xy: FloatArray, odometry: Odometry | None = None) -> DriveResult:
        """Plan on the realised grid and drive the base there from where it is (simulated; the
        default, non-episodic drive: the simulation state carries over).

        With ``odometry`` (noisy) the base plans from where it believes it is and steers by
        its belief (the path shifted by minus the error), then the drive's drift is drawn."""
        planner = self.real_planner
        base = self.base
        here = base.pose()[:2]
        offset = None if odometry is None else odometry.error[:2].copy()
        if offset is not None:
            here = here + offset
        goal = self.reachable_goal(here, goal_xy)
        path = None if goal is None else planner.path(here, goal)
        if path is None:
            drive = base.drive(np.zeros((0, 2)))
        else:
            wps = path[1:] if len(path) > 1 else path
            drive = base.drive(wps if offset is None else wps - offset)
        if odometry is not None:
            odometry.drift(drive.distance)
        return drive

    def rest(self, pose: FloatArray) -> None:
        """Put the simulation in the state of the base at rest at (3,) ``pose``: every hidden
        MuJoCo state (velocities, solver warm start, time) reset, so what follows depends on
        the pose alone."""
        mujoco.mj_resetData(self.world.model, self.world.data)
        self.base.set_pose(pose)

    def move(
        self, pose: FloatArray, k: int, config: EnvConfig, odometry: Odometry | None = None
    ) -> tuple[DriveResult, FloatArray]:
        """Drive from rest pose (3,) ``pose`` to inspect object ``k``; the base settles after
        (the episodic drive, ``EnvConfig.episodic_drives``).

        Plans on the realised grid (the base's local view of obstacles) to the reachable goal of
        object ``k``'s inspection point and drives there in simulation. The rest pose after:
        the goal cell's centre when the drive reached it, else the centre of the free cell
        nearest to where the base stopped; yaw turned towards the object's prior centre (a
        turn on the spot: it adds no distance). The returned trajectory (K + 2, 3) is the
        drive's, then that rest pose; the simulation is left at rest there.

        With ``odometry`` (noisy) ``pose`` is the TRUE rest pose; the base plans, steers and
        settles by its belief (``true + odometry.error``; the drive's drift is drawn after the
        drive, before it settles) and the rest pose returned is the true one.

        Returns:
            (the drive, (3,) the (true) rest pose after it).
        """
        self.rest(pose)
        planner = self.real_planner
        here = np.asarray(pose[:2], dtype=np.float64)
        offset = None if odometry is None else odometry.error[:2].copy()
        if offset is not None:
            here = here + offset  # where the base believes it starts
        goal = self.reachable_goal(here, self.inspection_xy(k, self.plan_xy(), config))
        path = None if goal is None else planner.path(here, goal)
        if path is None:
            drive = self.base.drive(np.zeros((0, 2)))
        else:
            wps = path[1:] if len(path) > 1 else path
            drive = self.base.drive(wps if offset is None else wps - offset)
        end = drive.trajectory[-1, :2]
        if odometry is not None:
            odometry.drift(drive.distance)
            end = end + odometry.error[:2]  # where the base believes it stopped
        if drive.reached and goal is not None and path is not None:
            cell = goal
        else:
            comp = int(planner.labels[planner.grid.index(*planner.grid.cell_of(here))])
            near = planner.nearest_free(end, comp if comp >= 0 else None)
            cell = near if near is not None else planner.grid.index(*planner.grid.cell_of(end))
        xy = planner.cell_xy(int(cell))
        target = self.prior.centroids[self.prior_rows[k], :2]
        yaw = math.atan2(float(target[1] - xy[1]), float(target[0] - xy[0]))
        stop = np.array([xy[0], xy[1], yaw], dtype=np.float64)
        if odometry is not None:
            stop = odometry.true_of(stop)  # settled where it believes the cell centre is
        self.base.set_pose(stop)
        traj = np.concatenate([drive.trajectory, stop[None, :]])
        return replace(drive, trajectory=traj), stop


def build_pair_world(
    scene: Scene,
    prior_id: str,
    realised_id: str,
    rows: NDArray[np.int64],
    true_changed: BoolArray,
    transform: FloatArray,
    config: EnvConfig,
    backdrop: trimesh.Trimesh | None = None,
) -> PairWorld:
    """Build the realised world (with the base), both occupancy grids and the sensor.

    Args:
        rows: (N,) rows of the inspectable objects in the prior scan's object set.
        true_changed: (N,) their ground-truth change flags.
        transform: (4, 4) realised -> prior frame (:func:`vsg_sim.envs.episodes.pair_transform`).
        backdrop: an optional mesh rendered behind the objects (never sensed).
    """
    cfg = config
    prior_objs = scene.scan(prior_id).objects
    real_objs = transform_objects(scene.scan(realised_id).objects, transform)
    bounds = RoomBounds.from_objects([prior_objs, real_objs], cfg.world.room_margin)
    centre = bounds.floor[0] if bounds.floor is not None else bounds.centre
    prior = place_objects(prior_objs, cfg.world, cfg.robot, bounds.floor_z, centre)
    real = place_objects(real_objs, cfg.world, cfg.robot, bounds.floor_z, centre)
    inflation = cfg.robot.radius + cfg.nav.clearance
    prior_planner = GridPlanner(build_grid(prior, bounds, inflation, cfg.nav.resolution))
    real_planner = GridPlanner(build_grid(real, bounds, inflation, cfg.nav.resolution))
    if not (real_planner.labels >= 0).any() or not (prior_planner.labels >= 0).any():
        raise EpisodeError(
            f"scene {scene.scene_id}, pair ({prior_id}, {realised_id}): no free space for a "
            f"base of radius {cfg.robot.radius} m (the room is too cluttered or too small)"
        )
    comp = real_planner.largest_component()
    both = (real_planner.labels == comp) & (prior_planner.labels >= 0)
    start_cells = np.flatnonzero(both)
    if len(start_cells) == 0:
        start_cells = np.flatnonzero(real_planner.labels == comp)
    starts = pair_start_poses(
        real_planner, start_cells, cfg.start_poses, scene.scene_id, prior_id, realised_id
    )
    world = build_world(real, bounds, cfg.world, cfg.robot, np.zeros(3), backdrop)
    base = Base(world.model, world.data, cfg.robot)
    belief = build_world(as_boxes(prior), bounds, cfg.world)
    prior_row_of = prior.row_of()
    object_ids = prior_objs.instance_ids[rows]
    placement_rows = np.array([prior_row_of[int(i)] for i in object_ids], dtype=np.int64)
    return PairWorld(
        scene=scene,
        prior_id=prior_id,
        realised_id=realised_id,
        object_ids=object_ids.copy(),
        prior_rows=placement_rows,
        true_changed=true_changed,
        prior=prior,
        bounds=bounds,
        world=world,
        base=base,
        sensor=ChangeSensor(world, prior, cfg.sensor, base.body_id),
        belief_caster=RayCaster(belief),
        prior_planner=prior_planner,
        real_planner=real_planner,
        start_cells=start_cells,
        start_poses=starts,
    )


def pair_start_poses(
    planner: GridPlanner,
    start_cells: NDArray[np.int64],
    count: int,
    scene_id: str,
    prior_id: str,
    realised_id: str,
) -> FloatArray:
    """(S, 3) the pair's start poses: ``S = min(count, len(start_cells))`` distinct cells of
    ``start_cells`` (their centres) and uniform yaws, drawn from a generator seeded by the
    pair's ids (CRC32: the same in every process and run), so that every env sees the same."""
    key = f"{scene_id}/{prior_id}/{realised_id}".encode()
    rng = np.random.default_rng(zlib.crc32(key))
    n = min(count, len(start_cells))
    cells = rng.choice(start_cells, size=n, replace=False)
    yaws = rng.uniform(-math.pi, math.pi, size=n)
    out = np.zeros((n, 3))
    for i, c in enumerate(cells):
        out[i, :2] = planner.cell_xy(int(c))
    out[:, 2] = yaws
    return out


__all__ = ["PairWorld", "build_pair_world", "pair_start_poses"]
