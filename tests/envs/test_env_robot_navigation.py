"""The base drives where it is told, at its limits, never through furniture; grids and paths."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tests.envs.env_helpers import objects
from vsg_sim.envs.navigation import GridPlanner, NavConfig, build_grid, find_viewpoint
from vsg_sim.envs.robot import Base, RobotConfig
from vsg_sim.envs.sensing import RayCaster
from vsg_sim.envs.world import RoomBounds, WorldConfig, build_world, place_objects

CFG, RC, NAV = WorldConfig(), RobotConfig(), NavConfig()


def _room(*items, start=(0.5, 0.5, 0.0)):
    objs = objects(*items)
    bounds = RoomBounds(np.array([0.0, 0.0]), np.array([6.0, 4.0]), 0.0, 2.5)
    placement = place_objects(objs, CFG, RC, 0.0)
    world = build_world(placement, bounds, CFG, RC, np.array(start))
    return world, Base(world.model, world.data, RC), placement, bounds


def _footprint_distance(xy: np.ndarray, centre, half) -> np.ndarray:
    d = np.abs(xy - np.asarray(centre)[:2]) - np.asarray(half)
    return np.hypot(np.maximum(d[:, 0], 0), np.maximum(d[:, 1], 0))


def test_drive_follows_waypoints_and_reports_the_distance_driven() -> None:
    world, base, _, _ = _room((1, "cup", (3.0, 2.0, 0.06), (0.1, 0.1, 0.12)))
    res = base.drive(np.array([[3.5, 0.5], [3.5, 2.5]]))
    assert res.reached
    np.testing.assert_allclose(base.pose()[:2], [3.5, 2.5], atol=RC.waypoint_tolerance)
    # the distance is what the base drove: a bit less than the corner-to-corner polyline
    # (it cuts the corner within the lookahead), never more than the polyline
    assert 3.5 < res.distance <= 5.0 + 1e-6
    steps = np.linalg.norm(np.diff(res.trajectory[:, :2], axis=0), axis=1)
    assert res.distance == pytest.approx(steps.sum())
    assert res.sim_steps == (len(res.trajectory) - 1) * RC.control_substeps
    assert world.warnings() == {}


def test_speed_and_yaw_rate_stay_within_the_limits() -> None:
    _, base, _, _ = _room((1, "cup", (3.0, 2.0, 0.06), (0.1, 0.1, 0.12)))
    res = base.drive(np.array([[5.5, 0.5], [5.5, 3.5], [0.5, 3.5]]))
    dt = base.model.opt.timestep * RC.control_substeps
    speed = np.linalg.norm(np.diff(res.trajectory[:, :2], axis=0), axis=1) / dt
    assert speed.max() <= RC.max_speed * 1.02
    yaw_rate = np.abs(np.diff(np.unwrap(res.trajectory[:, 2]))) / dt
    assert yaw_rate.max() <= RC.max_yaw_rate * 1.02
    # physics runs far faster than real time is checked in the benchmark; here: it moved
    assert res.distance > 8.0


def test_the_base_never_passes_through_furniture() -> None:
    table = (1, "table", (3.0, 2.0, 0.37), (1.2, 2.0, 0.74))
    _world, base, _, _ = _room(table, start=(1.0, 2.0, 0.0))
    res = base.drive(np.array([[5.0, 2.0]]))  # straight through the table
    assert not res.reached
    d = _footprint_distance(res.trajectory[:, :2], table[2], (0.6, 1.0))
    assert d.min() >= RC.radius - 0.02
    assert res.distance < 1.6  # stopped at the table's edge (1.0 -> 2.15), then stalled


def test_grid_marks_inflated_footprints_and_walls() -> None:
    _, _, placement, bounds = _room((1, "table", (3.0, 2.0, 0.37), (1.2, 2.0, 0.74)))
    grid = build_grid(placement, bounds, RC.radius + NAV.clearance, NAV.resolution)
    c = grid.centres().reshape(-1, 2)
    free = grid.free.ravel()
    d = _footprint_distance(c, (3.0, 2.0), (0.6, 1.0))
    assert not free[d <= 0.3].any()
    assert free[
        (d > 0.31) & (c[:, 0] > 0.31) & (c[:, 0] < 5.69) & (c[:, 1] > 0.31) & (c[:, 1] < 3.69)
    ].all()


def test_paths_avoid_obstacles_and_distance_matrix_is_symmetric() -> None:
    _, _, placement, bounds = _room((1, "wardrobe", (3.0, 1.5, 1.0), (0.6, 3.0, 2.0)))
    grid = build_grid(placement, bounds, RC.radius + NAV.clearance, NAV.resolution)
    planner = GridPlanner(grid)
    goal = grid.index(*grid.cell_of(np.array([5.0, 0.5])))
    path = planner.path(np.array([1.0, 0.5]), goal)
    assert path is not None
    for a, b in itertools.pairwise(path):
        assert grid.segment_free(a, b) or np.allclose(a, path[0])
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert length > 7.0  # over the wardrobe's far end (y > 3.3), not through it (4 m)
    cells = np.array([goal, grid.index(*grid.cell_of(np.array([1.0, 0.5]))), grid.index(10, 50)])
    mat = planner.distance_matrix(cells)
    np.testing.assert_allclose(mat, mat.T)
    assert mat[0, 1] >= length - 1e-6  # grid paths are never shorter than the pulled string
    assert (np.diag(mat) == 0).all()


def test_viewpoint_is_free_in_range_and_sees_the_object() -> None:
    items = (
        (1, "cup", (5.2, 3.2, 0.06), (0.1, 0.1, 0.12)),
        (2, "wardrobe", (4.5, 3.2, 1.0), (0.6, 1.2, 2.0)),
    )
    _world, _, placement, bounds = _room(*items)
    grid = build_grid(placement, bounds, RC.radius + NAV.clearance, NAV.resolution)
    planner = GridPlanner(grid)
    caster = RayCaster(build_world(placement, bounds, CFG))
    comp = planner.largest_component()
    vp = find_viewpoint(planner, caster, 0, RC.sensor_height, 0.0, 2.0, NAV, comp)
    assert vp is not None and vp.visible >= 1
    assert grid.free.ravel()[vp.cell]
    eye = np.array([*vp.xy, RC.sensor_height])
    assert np.linalg.norm(placement.probes_of(0) - eye, axis=1).min() <= 2.0
    assert vp.xy[0] > 4.5  # the cup is seen from its own side of the wardrobe


def test_nav_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="resolution"):
        NavConfig(resolution=0.0)
    with pytest.raises(ValueError, match="range_margin"):
        NavConfig(range_margin=1.5)
    with pytest.raises(ValueError, match="max_candidates"):
        NavConfig(max_candidates=0)
    assert math.isfinite(NavConfig().clearance)
