"""One (prior, realised) scan pair built as a simulated world, and its physics queries.

dm_control's split: this module answers *where* (viewpoints, reachable goals, driving along a
path, what the sensor sees from a point); :mod:`vsg_sim.envs.change_detection` decides *what it means*
(reward, termination, what counts as found). A :class:`PairWorld` is built once per pair and
reused by the env's episode cache when the pair comes again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray

from vsg_sim.data.scene import Scene
from vsg_sim.envs.config import EnvConfig, EpisodeError
from vsg_sim.envs.navigation import GridPlanner, Viewpoint, build_grid, find_viewpoint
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
    viewpoints: dict[int, Viewpoint | None] = field(default_factory=dict)

    @property
    def num_objects(self) -> int:
        return len(self.object_ids)

    # -- viewpoints (planned on the prior map) ---------------------------------------------------
    def viewpoint(self, k: int, start_xy: FloatArray, config: EnvConfig) -> Viewpoint | None:
        """Object ``k``'s viewpoint on the prior map, in the component of ``start_xy`` (cached
        per pair: the first episode's start decides the component)."""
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

    def drive_to(self, goal_xy: FloatArray) -> DriveResult:
        """Plan on the realised grid and drive the base there (simulated)."""
        planner = self.real_planner
        base = self.base
        here = base.pose()[:2]
        goal = self.reachable_goal(here, goal_xy)
        if goal is None:
            return base.drive(np.zeros((0, 2)))
        path = planner.path(here, goal)
        if path is None:
            return base.drive(np.zeros((0, 2)))
        return base.drive(path[1:] if len(path) > 1 else path)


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
    )


__all__ = ["PairWorld", "build_pair_world"]
