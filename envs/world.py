"""The MuJoCo world of one scan: floor, room walls, one named body per object, and the base.

:func:`place_objects` turns an :class:`~vsg_sim.data.scene.ObjectSet` (already in the frame the world
is built in) into a :class:`Placement`: per object its canonical frame (z up), the template it
is drawn with, whether it is an obstacle for the base, and the probe points the change sensor
looks at. :func:`build_world` compiles a placement into a :class:`World` with ``mujoco.MjSpec``.

Names in the compiled model (every body, geom, camera and light is named):

* ``floor``, ``wall_xmin`` / ``wall_xmax`` / ``wall_ymin`` / ``wall_ymax``, camera ``top``,
  light ``sun``;
* ``obj_<instance id>`` (body), ``obj_<id>_visual`` (its shape: a template mesh ``mesh_<id>``
  or a box) and, for template objects that block the base, ``obj_<id>_collision`` (the
  oriented box, alpha 0: it collides but rays and cameras do not see it);
* the base (see :mod:`vsg_sim.envs.robot`).

Geom groups: 0 objects and walls (what the sensor's rays see), 1 the base, 2 the floor, 3
collision boxes,
4 an optional backdrop mesh (a real scan's ``mesh.refined.v2.obj``; rendered, never sensed).
Objects of the classes in :data:`EXCLUDED_LABELS` (floor, ceiling) are not built: the world
has its own floor and no ceiling, so the top-down camera sees the room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
import trimesh
from numpy.typing import NDArray

from vsg_sim.data.scene import ObjectSet
from vsg_sim.envs.robot import RobotConfig, add_base
from vsg_sim.envs.templates import build_template, class_rgba, is_lit, template_kind

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Classes that are not built as bodies (the world has its own floor and no ceiling).
EXCLUDED_LABELS = frozenset({"floor", "ceiling"})
#: Geom groups (see the module docstring).
GROUP_OBJECTS, GROUP_ROBOT, GROUP_FLOOR, GROUP_COLLISION, GROUP_BACKDROP = 0, 1, 2, 3, 4
#: ``geomgroup`` of the sensor's rays: objects and walls only.
SENSOR_GEOMGROUP = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
#: The file of a real 3RScan scan folder shown as the backdrop.
BACKDROP_FILE = "mesh.refined.v2.obj"


@dataclass(frozen=True)
class WorldConfig:
    """How a scan becomes a world.

    Attributes:
        timestep: physics step (s); the implicit-fast integrator keeps the base stable.
        templates: draw known classes with their templates (else every object is a box).
        room_margin: free space between the objects' bounding rectangle and the walls (m).
        wall_thickness: thickness of the four room walls (m).
        flat_height: objects lower than this (rugs, carpets) are driven over (m).
        render_size: (width, height) of the offscreen buffer for ``rgb_array`` frames.
    """

    timestep: float = 0.02
    templates: bool = True
    room_margin: float = 0.6
    wall_thickness: float = 0.1
    flat_height: float = 0.05
    render_size: tuple[int, int] = (320, 320)

    def __post_init__(self) -> None:
        for name in ("timestep", "room_margin", "wall_thickness", "flat_height"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"WorldConfig.{name} must be a positive number, got {v!r}")
        if self.timestep > 0.05:
            raise ValueError(f"WorldConfig.timestep {self.timestep} s is too coarse (max 0.05)")
        w, h = self.render_size
        if not (isinstance(w, int) and isinstance(h, int) and 16 <= w <= 4096 and 16 <= h <= 4096):
            raise ValueError(f"WorldConfig.render_size must be two ints in 16..4096, got {(w, h)}")


@dataclass(frozen=True)
class RoomBounds:
    """The room: rectangle ``[lo, hi]`` (x, y, m) at height ``floor_z``, walls ``height`` tall.

    ``floor`` is the footprint of the scan's ``floor`` object, ``((2,) centre, (2,) half sizes,
    yaw)``, or ``None``: when known, the base only drives inside it (rooms need not be axis
    aligned in a scan's frame, and the rectangle's corners outside the real walls are no room).
    """

    lo: FloatArray
    hi: FloatArray
    floor_z: float
    height: float
    floor: tuple[FloatArray, FloatArray, float] | None = None

    @property
    def centre(self) -> FloatArray:
        return (self.lo + self.hi) / 2.0

    @property
    def size(self) -> FloatArray:
        return self.hi - self.lo

    @staticmethod
    def from_objects(sets: list[ObjectSet], margin: float) -> RoomBounds:
        """Bounds that hold every object of ``sets`` (all in one frame) plus ``margin``."""
        corners = []
        for objs in sets:
            keep = [i for i, lab in enumerate(objs.labels) if lab != "ceiling"]
            if keep:
                corners.append(
                    _box_corners(objs.centroids[keep], objs.extents[keep], objs.rotations[keep])
                )
        if not corners:
            raise ValueError("cannot size a room: no objects")
        pts = np.concatenate(corners).reshape(-1, 3)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        floor = None
        for objs in sets:  # the first set (the prior map) that holds a floor
            rows = [i for i, lab in enumerate(objs.labels) if lab == "floor"]
            if rows:
                area = [float(objs.extents[i, 0] * objs.extents[i, 1]) for i in rows]
                k = rows[int(np.argmax(area))]
                frame, ext, upright = _canonical(
                    objs.rotations[k][None], objs.extents[k][None], np.zeros(1, dtype=bool)
                )
                if upright[0]:
                    yaw = float(np.arctan2(frame[0, 1, 0], frame[0, 0, 0]))
                    floor = (objs.centroids[k, :2].copy(), ext[0, :2] / 2.0, yaw)
                break
        return RoomBounds(
            lo[:2] - margin, hi[:2] + margin, float(lo[2]), float(max(hi[2] - lo[2], 2.0)), floor
        )


def _box_corners(centroids: FloatArray, extents: FloatArray, rotations: FloatArray) -> FloatArray:
    """(N, 8, 3) corners of oriented boxes."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    local = signs[None, :, :] * (extents[:, None, :] / 2.0)
    return centroids[:, None, :] + np.einsum("nij,nkj->nki", rotations, local)


@dataclass(frozen=True)
class Placement:
    """Objects ready to be built or sensed. ``N`` objects, ``P`` probe points in all.

    Attributes:
        instance_ids: (N,) int64 sorted ids.
        labels: N class labels.
        class_ids: (N,) int64 taxonomy class indices.
        states: N state sets.
        centroids: (N, 3) box centres (world frame, m).
        extents: (N, 3) full side lengths along the canonical axes (x, y, z up).
        frames: (N, 3, 3) canonical rotation; column k is canonical axis k in the world.
        kinds: N template kinds, ``None`` for a box.
        obstacle: (N,) bool, the object blocks the base (collision geom and occupancy).
        probes: (P, 3) sensor probe points (world frame).
        probe_offsets: (N + 1,) int64; object i owns ``probes[probe_offsets[i]:probe_offsets[i+1]]``.
    """

    instance_ids: IntArray
    labels: tuple[str, ...]
    class_ids: IntArray
    states: tuple[frozenset[str], ...]
    centroids: FloatArray
    extents: FloatArray
    frames: FloatArray
    kinds: tuple[str | None, ...]
    obstacle: BoolArray
    probes: FloatArray
    probe_offsets: IntArray

    def __len__(self) -> int:
        return int(self.instance_ids.shape[0])

    def probes_of(self, i: int) -> FloatArray:
        """(P_i, 3) probe points of object row ``i``."""
        return self.probes[self.probe_offsets[i] : self.probe_offsets[i + 1]]

    def row_of(self) -> dict[int, int]:
        return {int(v): k for k, v in enumerate(self.instance_ids)}

    def footprints(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Planar footprints: (N, 2) centres, (N, 2) half sizes, (N,) yaw of the canonical x axis."""
        yaw = np.arctan2(self.frames[:, 1, 0], self.frames[:, 0, 0])
        return self.centroids[:, :2].copy(), self.extents[:, :2] / 2.0, yaw

    def z_range(self) -> tuple[FloatArray, FloatArray]:
        """(N,) bottom and top heights of the boxes."""
        hz = (np.abs(self.frames[:, 2, :]) * (self.extents / 2.0)).sum(axis=1)
        return self.centroids[:, 2] - hz, self.centroids[:, 2] + hz


_BOX_PROBE_SIGNS = np.array(
    [[0, 0, 0], [-0.8, 0, 0], [0.8, 0, 0], [0, -0.8, 0], [0, 0.8, 0], [0, 0, -0.8], [0, 0, 0.8]],
    dtype=np.float64,
)


def _canonical(
    rotations: FloatArray, extents: FloatArray, long_y: BoolArray
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Reorder box axes so the one closest to world z is canonical z (pointing up).

    The longer horizontal side becomes canonical x (canonical y where ``long_y``, for beds).
    Args: (N, 3, 3) rotations, (N, 3) extents, (N,) bool. Returns (N, 3, 3) right-handed
    frames, (N, 3) extents in canonical order and (N,) whether a box stands upright
    (its up axis within ~25 degrees of world z).
    """
    n = len(rotations)
    up = np.abs(rotations[:, 2, :]).argmax(axis=1)  # (N,)
    idx = np.arange(n)
    zc = rotations[idx, 2, up]
    upright = np.abs(zc) > 0.9
    z = rotations[idx, :, up] * np.where(zc >= 0, 1.0, -1.0)[:, None]
    a = (up + 1) % 3
    b = (up + 2) % 3
    ea, eb = extents[idx, a], extents[idx, b]
    swap = (ea >= eb) == long_y
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    x = rotations[idx, :, a]
    y = np.stack(
        [
            z[:, 1] * x[:, 2] - z[:, 2] * x[:, 1],
            z[:, 2] * x[:, 0] - z[:, 0] * x[:, 2],
            z[:, 0] * x[:, 1] - z[:, 1] * x[:, 0],
        ],
        axis=1,
    )
    frames = np.stack([x, y, z], axis=2)
    ext = np.stack([extents[idx, a], extents[idx, b], extents[idx, up]], axis=1)
    return frames, ext, upright


def place_objects(
    objects: ObjectSet,
    config: WorldConfig,
    robot: RobotConfig,
    floor_z: float,
    facing: FloatArray | None = None,
) -> Placement:
    """Canonical frames, templates, obstacle flags and probe points of ``objects``.

    ``objects`` must already be in the world frame; ``floor`` and ``ceiling`` are dropped.
    A box does not say which side is the front of a shelf or a sofa: when ``facing`` (2,) is
    given (the room's centre), every template turns its front (canonical -y) towards it, as
    furniture stands with its back to the wall.
    """
    rows = np.array(
        [i for i, lab in enumerate(objects.labels) if lab not in EXCLUDED_LABELS], dtype=np.int64
    )
    n = len(rows)
    labels = tuple(objects.labels[i] for i in rows)
    states = tuple(objects.states[i] for i in rows)
    kinds: list[str | None] = [template_kind(lab) if config.templates else None for lab in labels]
    long_y = np.array([k == "bed" for k in kinds], dtype=bool)
    frames, extents, upright = _canonical(
        objects.rotations[rows].reshape(n, 3, 3), objects.extents[rows].reshape(n, 3), long_y
    )
    centroids = objects.centroids[rows].reshape(n, 3).copy()
    if facing is not None and n:
        to_centre = np.asarray(facing, dtype=np.float64)[:2] - centroids[:, :2]
        back = np.einsum("ni,ni->n", frames[:, :2, 1], to_centre) > 0  # +y points inwards
        frames[back, :, 0] *= -1.0
        frames[back, :, 1] *= -1.0
    kinds = [k if up else None for k, up in zip(kinds, upright.tolist(), strict=True)]
    probes, offsets = _probes(centroids, extents, frames, kinds, states)
    half_z = (np.abs(frames[:, 2, :]) * (extents / 2.0)).sum(axis=1)
    bottom, top = centroids[:, 2] - half_z, centroids[:, 2] + half_z
    obstacle = (bottom < floor_z + robot.height) & (top > floor_z + config.flat_height)
    return Placement(
        instance_ids=objects.instance_ids[rows].copy(),
        labels=labels,
        class_ids=objects.class_ids[rows].copy(),
        states=states,
        centroids=centroids,
        extents=extents,
        frames=frames,
        kinds=tuple(kinds),
        obstacle=obstacle,
        probes=probes,
        probe_offsets=offsets,
    )


def _probes(
    centroids: FloatArray,
    extents: FloatArray,
    frames: FloatArray,
    kinds: list[str | None],
    states: tuple[frozenset[str], ...],
) -> tuple[FloatArray, IntArray]:
    """World probe points of every object (templates' own, else the box's seven)."""
    n = len(kinds)
    local = _BOX_PROBE_SIGNS[None, :, :] * (extents[:, None, :] / 2.0)  # (N, 7, 3)
    parts: list[FloatArray] = []
    counts = np.zeros(n, dtype=np.int64)
    for k in range(n):
        kind = kinds[k]
        pts = local[k] if kind is None else build_template(kind, extents[k], states[k]).probes
        parts.append(centroids[k] + pts @ frames[k].T)
        counts[k] = len(pts)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return (np.concatenate(parts) if parts else np.zeros((0, 3))), offsets


def as_boxes(placement: Placement) -> Placement:
    """The same objects drawn as plain boxes (box probe points): the robot's belief world."""
    kinds: list[str | None] = [None] * len(placement)
    probes, offsets = _probes(
        placement.centroids, placement.extents, placement.frames, kinds, placement.states
    )
    return replace(placement, kinds=tuple(kinds), probes=probes, probe_offsets=offsets)


def transform_objects(objects: ObjectSet, transform: FloatArray) -> ObjectSet:
    """``objects`` moved by the rigid (4, 4) ``transform`` (centroids and box axes)."""
    rot = transform[:3, :3]
    return ObjectSet(
        instance_ids=objects.instance_ids,
        class_ids=objects.class_ids,
        labels=objects.labels,
        attributes=objects.attributes,
        states=objects.states,
        centroids=objects.centroids @ rot.T + transform[:3, 3],
        extents=objects.extents,
        rotations=np.einsum("ij,njk->nik", rot, objects.rotations),
    )


def _quat(frame: FloatArray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(frame, dtype=np.float64).ravel())
    return q.tolist()


@dataclass
class World:
    """A compiled world with every id the simulation needs resolved once.

    Attributes:
        model, data: MuJoCo model and data (both pickle).
        placement: the simulated objects.
        bounds: the room.
        object_body: (N,) int body id of each placement row.
        geom_object: (ngeom,) int placement row owning each geom, -1 for none.
        has_robot: whether the base was added.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    placement: Placement
    bounds: RoomBounds
    object_body: IntArray
    geom_object: IntArray
    has_robot: bool

    def warnings(self) -> dict[str, int]:
        """Non-zero MuJoCo warning counters (empty: none raised)."""
        out = {}
        for k in range(len(self.data.warning)):
            n = int(self.data.warning[k].number)
            if n:
                out[mujoco.mjtWarning(k).name] = n
        return out


def build_world(
    placement: Placement,
    bounds: RoomBounds,
    config: WorldConfig,
    robot: RobotConfig | None = None,
    start: FloatArray | None = None,
    backdrop: trimesh.Trimesh | None = None,
) -> World:
    """Compile ``placement`` into a MuJoCo world (with the base at ``start`` when ``robot``).

    Args:
        placement: objects in the world frame (:func:`place_objects`).
        bounds: room rectangle, floor height and wall height.
        config: world options.
        robot: base geometry and limits; ``None`` builds a world without a base (a belief
            world used only for line-of-sight queries).
        start: (3,) x, y, yaw of the base.
        backdrop: an optional mesh rendered behind everything (group 4, no collision, not sensed).
    """
    spec = build_spec(placement, bounds, config, robot, start, backdrop)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = np.array(
        [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"obj_{int(i)}")
            for i in placement.instance_ids
        ],
        dtype=np.int64,
    )
    body_row = np.full(model.nbody, -1, dtype=np.int64)
    body_row[body] = np.arange(len(body))
    geom_object = body_row[model.geom_bodyid]
    return World(model, data, placement, bounds, body, geom_object, robot is not None)


def build_spec(
    placement: Placement,
    bounds: RoomBounds,
    config: WorldConfig,
    robot: RobotConfig | None = None,
    start: FloatArray | None = None,
    backdrop: trimesh.Trimesh | None = None,
) -> mujoco.MjSpec:
    """The :class:`mujoco.MjSpec` of :func:`build_world` (not compiled; MjSpec does not pickle)."""
    spec = mujoco.MjSpec()
    spec.modelname = "vsg_world"
    spec.option.timestep = config.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    w, h = config.render_size
    spec.visual.global_.offwidth = max(w, 640)
    spec.visual.global_.offheight = max(h, 480)
    wb = spec.worldbody
    fz = bounds.floor_z
    c, size = bounds.centre, bounds.size
    wb.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[size[0] / 2 + 1.0, size[1] / 2 + 1.0, 0.05],
        pos=[c[0], c[1], fz],
        rgba=[0.82, 0.8, 0.76, 1.0],
        contype=0,
        conaffinity=0,
        group=GROUP_FLOOR,  # not an object: a ray that reaches the floor sees nothing
    )
    t = config.wall_thickness
    wall_z = fz + bounds.height / 2
    for name, pos, half in (
        ("wall_xmin", (bounds.lo[0] - t / 2, c[1]), (t / 2, size[1] / 2 + t)),
        ("wall_xmax", (bounds.hi[0] + t / 2, c[1]), (t / 2, size[1] / 2 + t)),
        ("wall_ymin", (c[0], bounds.lo[1] - t / 2), (size[0] / 2 + t, t / 2)),
        ("wall_ymax", (c[0], bounds.hi[1] + t / 2), (size[0] / 2 + t, t / 2)),
    ):
        wb.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half[0], half[1], bounds.height / 2],
            pos=[pos[0], pos[1], wall_z],
            rgba=[0.9, 0.9, 0.88, 1.0],
            group=GROUP_OBJECTS,
        )
    span = float(max(size[0], size[1])) + 2 * t + 0.2
    cam = wb.add_camera(name="top", pos=[c[0], c[1], fz + bounds.height + 5.0])
    cam.proj = mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    cam.fovy = span
    sun = wb.add_light(name="sun", pos=[c[0], c[1], fz + bounds.height + 4.0], dir=[0.3, 0.2, -1.0])
    sun.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    sun.diffuse = [0.6, 0.6, 0.6]
    sun.ambient = [0.3, 0.3, 0.3]
    spec.add_material(name="lit", emission=0.8)
    for k in range(len(placement)):
        _add_object(spec, placement, k)
    if backdrop is not None:
        mesh = spec.add_mesh(name="backdrop_mesh")
        mesh.uservert = np.asarray(backdrop.vertices, dtype=np.float64).ravel().tolist()
        mesh.userface = np.asarray(backdrop.faces, dtype=np.int32).ravel().tolist()
        wb.add_geom(
            name="backdrop",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname="backdrop_mesh",
            contype=0,
            conaffinity=0,
            mass=1.0,
            group=GROUP_BACKDROP,
            rgba=[0.7, 0.7, 0.7, 0.5],
        )
    if robot is not None:
        pose = np.zeros(3) if start is None else np.asarray(start, dtype=np.float64)
        add_base(spec, robot, pose, fz)
    return spec


def _add_object(spec: mujoco.MjSpec, p: Placement, k: int) -> None:
    iid = int(p.instance_ids[k])
    frame, ext, kind = p.frames[k], p.extents[k], p.kinds[k]
    rgba = list(class_rgba(p.labels[k], p.states[k]))
    body = spec.worldbody.add_body(
        name=f"obj_{iid}", pos=p.centroids[k].tolist(), quat=_quat(frame)
    )
    half = np.maximum(ext / 2.0, 0.005).tolist()
    collide = 1 if p.obstacle[k] else 0
    material = "lit" if is_lit(p.states[k]) else ""
    if kind is None:
        body.add_geom(
            name=f"obj_{iid}_visual",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            rgba=rgba,
            contype=collide,
            conaffinity=collide,
            group=GROUP_OBJECTS,
            material=material,
        )
        return
    shape = build_template(kind, ext, p.states[k])
    mesh = spec.add_mesh(name=f"mesh_{iid}")
    mesh.uservert = shape.vertices.ravel().tolist()
    mesh.userface = shape.faces.ravel().tolist()
    body.add_geom(
        name=f"obj_{iid}_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=f"mesh_{iid}",
        rgba=rgba,
        contype=0,
        conaffinity=0,
        mass=1.0,
        group=GROUP_OBJECTS,
        material=material,
    )
    if collide:
        body.add_geom(
            name=f"obj_{iid}_collision",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            rgba=[0.0, 0.0, 0.0, 0.0],
            group=GROUP_COLLISION,
        )


# ---------------------------------------------------------------------------------------------
# Export and backdrop
# ---------------------------------------------------------------------------------------------
def placement_meshes(placement: Placement) -> list[tuple[str, trimesh.Trimesh]]:
    """One coloured trimesh per object, in the world frame: ``[(body name, mesh), ...]``."""
    out = []
    for k in range(len(placement)):
        ext, kind = placement.extents[k], placement.kinds[k]
        if kind is None:
            mesh = trimesh.creation.box(extents=np.maximum(ext, 0.01))
        else:
            mesh = build_template(kind, ext, placement.states[k]).to_trimesh()
        tf = np.eye(4)
        tf[:3, :3] = placement.frames[k]
        tf[:3, 3] = placement.centroids[k]
        mesh = mesh.copy()
        mesh.apply_transform(tf)
        rgba = (np.array(class_rgba(placement.labels[k], placement.states[k])) * 255).astype(
            np.uint8
        )
        mesh.visual.face_colors = np.tile(rgba, (len(mesh.faces), 1))
        out.append((f"obj_{int(placement.instance_ids[k])}", mesh))
    return out


def export_scene(placement: Placement, bounds: RoomBounds, path: Path | str) -> Path:
    """Write the objects and the floor as a GLB or OBJ file (by suffix) for inspection."""
    path = Path(path)
    if path.suffix.lower() not in (".glb", ".obj", ".ply", ".stl"):
        raise ValueError(f"export_scene: unsupported file type {path.suffix!r}; use .glb or .obj")
    scene = trimesh.Scene()
    floor = trimesh.creation.box(
        extents=[bounds.size[0], bounds.size[1], 0.01],
        transform=trimesh.transformations.translation_matrix(
            [bounds.centre[0], bounds.centre[1], bounds.floor_z - 0.005]
        ),
    )
    floor.visual.face_colors = np.tile(
        np.array([210, 205, 195, 255], np.uint8), (len(floor.faces), 1)
    )
    scene.add_geometry(floor, node_name="floor", geom_name="floor")
    for name, mesh in placement_meshes(placement):
        scene.add_geometry(mesh, node_name=name, geom_name=name)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene.export(str(path))
    return path


def load_backdrop(
    scan_folder: Path | str, transform: FloatArray | None = None
) -> trimesh.Trimesh | None:
    """The scan's ``mesh.refined.v2.obj`` (moved by (4, 4) ``transform``), or ``None`` if absent."""
    path = Path(scan_folder) / BACKDROP_FILE
    if not path.exists():
        return None
    loaded = trimesh.load(str(path), force="mesh", process=False)
    if not isinstance(loaded, trimesh.Trimesh):
        raise ValueError(f"{path}: not a triangle mesh")
    if transform is not None:
        loaded.apply_transform(transform)
    return loaded
