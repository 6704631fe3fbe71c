"""The world builder: names, frames, collision geoms, export."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import trimesh

from tests.envs.env_helpers import objects
from vsg_sim.data.scene import Scene
from vsg_sim.envs.robot import RobotConfig
from vsg_sim.envs.rooms import TRANSFORM_1
from vsg_sim.envs.world import (
    EXCLUDED_LABELS,
    RoomBounds,
    WorldConfig,
    build_world,
    export_scene,
    place_objects,
    transform_objects,
)


def _world(scene: Scene, templates: bool = True):
    cfg, rc = WorldConfig(templates=templates), RobotConfig()
    objs = scene.reference.objects
    bounds = RoomBounds.from_objects([objs], cfg.room_margin)
    placement = place_objects(objs, cfg, rc, bounds.floor_z)
    return build_world(placement, bounds, cfg, rc, np.array([3.0, 3.0, 0.0])), objs


def test_every_body_geom_camera_and_light_is_named(scene: Scene) -> None:
    world, objs = _world(scene)
    m = world.model
    for kind, count in (
        (mujoco.mjtObj.mjOBJ_BODY, m.nbody),
        (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
        (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam),
        (mujoco.mjtObj.mjOBJ_LIGHT, m.nlight),
    ):
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, count):
            assert mujoco.mj_id2name(m, kind, i), f"unnamed {kind} {i}"
    built = [
        i
        for i, lab in zip(objs.instance_ids, objs.labels, strict=True)
        if lab not in EXCLUDED_LABELS
    ]
    for iid in built:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"obj_{iid}") >= 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "obj_1") < 0  # the floor object
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "top") >= 0


def test_bodies_sit_at_the_box_centres_with_z_up(scene: Scene) -> None:
    world, _ = _world(scene)
    p = world.placement
    np.testing.assert_allclose(world.data.xpos[world.object_body], p.centroids, atol=1e-9)
    assert (p.frames[:, 2, 2] > 0.99).all()
    # canonical extents are a permutation of the data's extents
    for k, iid in enumerate(p.instance_ids):
        row = list(scene.reference.objects.instance_ids).index(iid)
        assert sorted(p.extents[k]) == pytest.approx(sorted(scene.reference.objects.extents[row]))


def test_template_objects_collide_with_an_invisible_box(scene: Scene) -> None:
    world, _ = _world(scene)
    m = world.model
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obj_5_collision")  # the table
    assert gid >= 0 and m.geom_rgba[gid, 3] == 0.0 and m.geom_contype[gid] == 1
    vis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obj_5_visual")
    assert m.geom_type[vis] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_contype[vis] == 0
    # the sink hangs above the base: no collision; the cup is a plain box
    sink = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obj_10_collision")
    assert sink < 0
    cup = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obj_12_visual")
    assert m.geom_type[cup] == mujoco.mjtGeom.mjGEOM_BOX


def test_door_state_is_visible_in_the_geometry(scene: Scene) -> None:
    cfg, rc = WorldConfig(), RobotConfig()
    meshes = []
    for state in ("closed", "open"):
        objs = objects(
            (1, "door", (0.0, 0.0, 1.0), (0.1, 0.9, 2.0)), states={1: frozenset({state})}
        )
        bounds = RoomBounds.from_objects([objs], cfg.room_margin)
        world = build_world(place_objects(objs, cfg, rc, bounds.floor_z), bounds, cfg)
        mid = world.model.geom_dataid[
            mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, "obj_1_visual")
        ]
        adr, n = world.model.mesh_vertadr[mid], world.model.mesh_vertnum[mid]
        meshes.append(world.model.mesh_vert[adr : adr + n].copy())
    span = [np.ptp(v, axis=0) for v in meshes]
    assert not np.allclose(span[0], span[1])  # the open panel swings out of the frame


def test_transform_objects_moves_centres_and_axes(scene: Scene) -> None:
    objs = scene.rescans[0].objects  # stored in the rescan's own frame
    moved = transform_objects(objs, TRANSFORM_1)
    row = list(moved.instance_ids).index(5)  # the table did not move in rescan 1
    ref_row = list(scene.reference.objects.instance_ids).index(5)
    np.testing.assert_allclose(
        moved.centroids[row], scene.reference.objects.centroids[ref_row], atol=1e-9
    )
    np.testing.assert_allclose(
        moved.rotations[row], scene.reference.objects.rotations[ref_row], atol=1e-9
    )


@pytest.mark.parametrize("suffix", [".glb", ".obj"])
def test_export_scene_round_trips_through_trimesh(scene: Scene, tmp_path, suffix: str) -> None:
    world, _ = _world(scene)
    path = export_scene(world.placement, world.bounds, tmp_path / f"room{suffix}")
    loaded = trimesh.load(str(path))
    lo, hi = loaded.bounds
    assert lo[0] <= world.bounds.lo[0] + 1e-6 and hi[0] >= 5.5
    with pytest.raises(ValueError, match="unsupported"):
        export_scene(world.placement, world.bounds, tmp_path / "room.fbx")


def test_world_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="timestep"):
        WorldConfig(timestep=-1.0)
    with pytest.raises(ValueError, match="timestep"):
        WorldConfig(timestep=0.2)
    with pytest.raises(ValueError, match="render_size"):
        WorldConfig(render_size=(2, 2))
    with pytest.raises(ValueError, match="radius"):
        RobotConfig(radius=math.nan)
    with pytest.raises(ValueError, match="control_substeps"):
        RobotConfig(control_substeps=0)


def test_backdrop_mesh_is_rendered_but_never_sensed_or_collided(scene: Scene, tmp_path) -> None:
    from vsg_sim.envs.world import GROUP_BACKDROP, SENSOR_GEOMGROUP, load_backdrop

    assert load_backdrop(tmp_path) is None
    wall = trimesh.creation.box(extents=[0.2, 6.0, 2.0])
    wall.apply_translation([1.0, 3.0, 1.0])
    wall.export(str(tmp_path / "mesh.refined.v2.obj"))
    backdrop = load_backdrop(tmp_path, np.eye(4))
    assert backdrop is not None
    cfg, rc = WorldConfig(), RobotConfig()
    objs = scene.reference.objects
    bounds = RoomBounds.from_objects([objs], cfg.room_margin)
    placement = place_objects(objs, cfg, rc, bounds.floor_z)
    world = build_world(placement, bounds, cfg, rc, np.array([3.0, 3.0, 0.0]), backdrop)
    gid = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, "backdrop")
    assert world.model.geom_group[gid] == GROUP_BACKDROP and world.model.geom_contype[gid] == 0
    geomid = np.array([-1], dtype=np.int32)
    pnt, vec = np.array([2.0, 3.0, 1.0]), np.array([-1.0, 0.0, 0.0])
    mujoco.mj_ray(world.model, world.data, pnt, vec, None, 1, -1, geomid)
    assert geomid[0] == gid  # a plain ray meets the backdrop first ...
    mujoco.mj_ray(world.model, world.data, pnt, vec, SENSOR_GEOMGROUP, 1, -1, geomid)
    assert geomid[0] != gid  # ... the sensor's rays pass through it
    assert world.geom_object[gid] == -1
