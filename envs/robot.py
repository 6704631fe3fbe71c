"""The mobile base: a planar x / y / yaw body with velocity actuators, and a waypoint follower.

The base is one body ``robot`` with three joints (``robot_x`` and ``robot_y`` slide along the
world axes, then ``robot_yaw`` turns about z), a collision cylinder ``robot_body`` that hits
furniture, a visual mast ``robot_mast`` and a site ``robot_sensor`` at the sensor's height.
Three velocity actuators (``robot_vx``, ``robot_vy``, ``robot_wz``) track commanded world-frame
velocities, clamped to the limits of :class:`RobotConfig`.

:class:`Base` drives the simulated base along a polyline with a simple holonomic controller
(head for the next waypoint, slow down before the last, turn to face the direction of travel)
and measures the distance the base ACTUALLY drove in simulation (summed ``qpos`` displacement),
not the length of the planned path: a base that is blocked by furniture drives less.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

ROBOT_BODY = "robot"
ROBOT_JOINTS = ("robot_x", "robot_y", "robot_yaw")
ROBOT_ACTUATORS = ("robot_vx", "robot_vy", "robot_wz")
ROBOT_GEOM = "robot_body"
ROBOT_SENSOR_SITE = "robot_sensor"


@dataclass(frozen=True)
class RobotConfig:
    """Geometry and limits of the base (SI units).

    Attributes:
        radius: collision cylinder radius (m); the occupancy grid is inflated by it.
        height: collision cylinder height (m); objects whose box starts above it are no obstacle.
        sensor_height: height of the change sensor above the floor (m).
        mass: base mass (kg).
        max_speed: translational speed limit (m/s).
        max_yaw_rate: rotational speed limit (rad/s).
        max_accel: acceleration used to plan the slow-down before the last waypoint (m/s^2).
        kv: velocity-actuator gain (N s/m); force limit is ``kv * max_speed * 2``.
        waypoint_tolerance: the base has arrived when it is this close to the goal (m).
        lookahead: switch to the next waypoint within this distance of the current one (m).
        control_substeps: physics steps per control update.
        stall_time: abort a drive when the base made no progress for this long (s).
    """

    radius: float = 0.25
    height: float = 0.5
    sensor_height: float = 1.2
    mass: float = 25.0
    max_speed: float = 1.0
    max_yaw_rate: float = 1.5
    max_accel: float = 1.5
    kv: float = 400.0
    waypoint_tolerance: float = 0.05
    lookahead: float = 0.2
    control_substeps: int = 2
    stall_time: float = 1.0

    def __post_init__(self) -> None:
        positive = (
            "radius",
            "height",
            "sensor_height",
            "mass",
            "max_speed",
            "max_yaw_rate",
            "max_accel",
            "kv",
            "waypoint_tolerance",
            "lookahead",
            "stall_time",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"RobotConfig.{name} must be a positive number, got {value!r}")
        if not (isinstance(self.control_substeps, int) and self.control_substeps >= 1):
            raise ValueError(
                f"RobotConfig.control_substeps must be an int >= 1, got {self.control_substeps!r}"
            )
        if self.sensor_height <= 0.0:
            raise ValueError("RobotConfig.sensor_height must be above the floor")


def add_base(spec: mujoco.MjSpec, config: RobotConfig, pose: FloatArray, floor_z: float) -> None:
    """Add the base body, joints, geoms, sensor site and actuators to ``spec``.

    Args:
        spec: the world being built.
        config: geometry and limits.
        pose: (3,) start x, y, yaw (yaw is set through the joint's reference position 0).
        floor_z: height of the floor (m); the cylinder floats 1 cm above it (no floor contact).
    """
    body = spec.worldbody.add_body(name=ROBOT_BODY, pos=[float(pose[0]), float(pose[1]), floor_z])
    body.add_joint(name="robot_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    body.add_joint(name="robot_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    body.add_joint(name="robot_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    half = config.height / 2.0
    body.add_geom(
        name=ROBOT_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[config.radius, half - 0.005, 0.0],
        pos=[0.0, 0.0, half + 0.01],
        mass=config.mass,
        rgba=[0.15, 0.15, 0.18, 1.0],
        group=1,
    )
    mast_half = max(config.sensor_height - config.height, 0.02) / 2.0
    body.add_geom(
        name="robot_mast",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.03, mast_half, 0.0],
        pos=[0.0, 0.0, config.height + mast_half],
        contype=0,
        conaffinity=0,
        mass=0.5,
        rgba=[0.8, 0.8, 0.85, 1.0],
        group=1,
    )
    body.add_geom(
        name="robot_heading",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.06, 0.04, 0.02],
        pos=[config.radius * 0.7, 0.0, config.height + 0.02],
        contype=0,
        conaffinity=0,
        mass=0.1,
        rgba=[0.9, 0.3, 0.1, 1.0],
        group=1,
    )
    body.add_site(name=ROBOT_SENSOR_SITE, pos=[0.0, 0.0, config.sensor_height], size=[0.04, 0, 0])
    force = config.kv * config.max_speed * 2.0
    for act, joint, limit in zip(
        ROBOT_ACTUATORS,
        ROBOT_JOINTS,
        (config.max_speed, config.max_speed, config.max_yaw_rate),
        strict=True,
    ):
        gain = config.kv if joint != "robot_yaw" else config.kv * 0.05
        a = spec.add_actuator(name=act, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_velocity(kv=gain)
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = [-limit, limit]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-force, force] if joint != "robot_yaw" else [-force * 0.05, force * 0.05]


def _wrap_traj(traj: list[tuple[float, float, float]]) -> FloatArray:
    out = np.array(traj, dtype=np.float64).reshape(-1, 3)
    out[:, 2] = (out[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return out


@dataclass(frozen=True)
class DriveResult:
    """What one drive did. ``K`` control ticks.

    Attributes:
        distance: metres the base actually moved in the plane (sum of per-tick displacements).
        sim_steps: physics steps taken.
        sim_time: simulated seconds.
        trajectory: (K + 1, 3) float64 x, y, yaw at every control tick, start included.
        reached: whether the base ended within ``waypoint_tolerance`` of the goal.
    """

    distance: float
    sim_steps: int
    sim_time: float
    trajectory: FloatArray
    reached: bool


class Base:
    """The base inside a compiled world: joint/actuator ids resolved once, pose and driving."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: RobotConfig) -> None:
        self.model = model
        self.data = data
        self.config = config
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ROBOT_JOINTS]
        aid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ROBOT_ACTUATORS]
        if min(jid) < 0 or min(aid) < 0:
            raise ValueError(
                "the model holds no robot base (add it with vsg_sim.envs.robot.add_base)"
            )
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jid], dtype=np.int64)
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in jid], dtype=np.int64)
        self.actuator_ids = np.array(aid, dtype=np.int64)
        self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        self.geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, ROBOT_GEOM)
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, ROBOT_SENSOR_SITE)
        self._origin = model.body_pos[self.body_id, :2].copy()
        self._qx, self._qy, self._qyaw = (int(a) for a in self.qpos_adr)

    # -- pose -----------------------------------------------------------------------------------
    def pose(self) -> FloatArray:
        """(3,) current x, y (world, m) and yaw (rad, wrapped to [-pi, pi))."""
        q = self.data.qpos
        yaw = (float(q[self._qyaw]) + math.pi) % (2 * math.pi) - math.pi
        return np.array(
            [self._origin[0] + q[self._qx], self._origin[1] + q[self._qy], yaw], dtype=np.float64
        )

    def set_pose(self, pose: FloatArray) -> None:
        """Teleport the base to (3,) ``pose`` at rest (used at reset, not while driving)."""
        q = self.data.qpos
        q[self._qx] = float(pose[0]) - self._origin[0]
        q[self._qy] = float(pose[1]) - self._origin[1]
        q[self._qyaw] = float(pose[2])
        self.data.qvel[self.dof_adr] = 0.0
        self.data.ctrl[self.actuator_ids] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def sensor_origin(self) -> FloatArray:
        """(3,) world position of the sensor site."""
        p = self.pose()
        return np.array([p[0], p[1], self.model.site_pos[self.site_id, 2] + self._floor_z()])

    def _floor_z(self) -> float:
        return float(self.model.body_pos[self.body_id, 2])

    # -- driving --------------------------------------------------------------------------------
    def drive(self, waypoints: FloatArray, max_time: float | None = None) -> DriveResult:
        """Follow the polyline (W, 2) ``waypoints`` (world x, y) and stop at its last point.

        Args:
            waypoints: (W, 2) float; the first may be the current position.
            max_time: simulated-time budget (s); default: 3x the polyline at full speed + 5 s.
        """
        m, d, cfg = self.model, self.data, self.config
        wps = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
        ox, oy = float(self._origin[0]), float(self._origin[1])
        qx, qy, qyaw = self._qx, self._qy, self._qyaw
        vx_adr, vy_adr = int(self.dof_adr[0]), int(self.dof_adr[1])
        ax, ay, aw = (int(a) for a in self.actuator_ids)
        x, y, yaw = ox + float(qpos[qx]), oy + float(qpos[qy]), float(qpos[qyaw])
        traj: list[tuple[float, float, float]] = [(x, y, yaw)]
        if len(wps) == 0:
            return DriveResult(0.0, 0, 0.0, _wrap_traj(traj), True)
        wp = [(float(a), float(b)) for a, b in wps]
        tail = [0.0] * len(wp)  # remaining path length after waypoint i
        for k in range(len(wp) - 2, -1, -1):
            tail[k] = tail[k + 1] + math.dist(wp[k], wp[k + 1])
        if max_time is None:
            max_time = 3.0 * (tail[0] + math.dist(wp[0], (x, y))) / cfg.max_speed + 5.0
        nsub = cfg.control_substeps
        dt = m.opt.timestep * nsub
        vmax, wmax, two_a = cfg.max_speed, cfg.max_yaw_rate, 2.0 * cfg.max_accel
        tol, look, half_tol = cfg.waypoint_tolerance, cfg.lookahead, 0.5 * cfg.waypoint_tolerance
        stall_time = cfg.stall_time
        two_pi, pi = 2.0 * math.pi, math.pi
        last = len(wp) - 1
        i = 0
        distance = t = stall = 0.0
        steps = 0
        best_remaining = math.inf
        reached = False
        hypot, sqrt, atan2 = math.hypot, math.sqrt, math.atan2
        mj_step = mujoco.mj_step
        while t < max_time:
            tx, ty = wp[i]
            dist_wp = hypot(tx - x, ty - y)
            while i < last and dist_wp < look:
                i += 1
                tx, ty = wp[i]
                dist_wp = hypot(tx - x, ty - y)
            remaining = dist_wp + tail[i]
            if i == last and dist_wp < tol and hypot(qvel[vx_adr], qvel[vy_adr]) < 0.05:
                reached = True
                break
            speed = min(vmax, sqrt(two_a * max(remaining - half_tol, 0.0)), 4.0 * remaining)
            if dist_wp > 1e-9:
                vx, vy = (tx - x) / dist_wp * speed, (ty - y) / dist_wp * speed
            else:
                vx = vy = 0.0
            wz = 0.0
            if speed > 0.2:
                err = (atan2(vy, vx) - yaw + pi) % two_pi - pi
                wz = max(-wmax, min(wmax, 3.0 * err))
            ctrl[ax] = vx
            ctrl[ay] = vy
            ctrl[aw] = wz
            mj_step(m, d, nsub)
            steps += nsub
            t += dt
            nx, ny = ox + qpos[qx], oy + qpos[qy]
            distance += hypot(nx - x, ny - y)
            x, y, yaw = float(nx), float(ny), float(qpos[qyaw])
            traj.append((x, y, yaw))
            if remaining < best_remaining - 0.01:
                best_remaining = remaining
                stall = 0.0
            else:
                stall += dt
                if stall > stall_time:
                    break
        ctrl[ax] = ctrl[ay] = ctrl[aw] = 0.0
        qvel[self.dof_adr] = 0.0  # the base brakes to rest before it senses
        return DriveResult(distance, steps, t, _wrap_traj(traj), reached)
