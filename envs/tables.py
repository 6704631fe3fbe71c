"""The table-driven backend: everything an episode of one pair can do, precomputed as arrays.

The tables are those of the episodic drives (``EnvConfig.episodic_drives``, which the tables
backend forces on; the default MuJoCo path is not episodic and has no tables). A drive
starts from a rest pose and ends in one (:meth:`~vsg_sim.envs.pair_world.PairWorld.move`),
so the pair's episodes move between finitely many *states*: its ``S`` start poses, then one
rest pose per (stop cell, object faced), almost always the viewpoint of the object inspected.
:func:`build_tables` explores them all, driving the MuJoCo base once from every state to every
object and reading the sensor (noise-free) from every state it reaches; stepping an env on
:class:`PairTables` is then a lookup. The noise is drawn at step time from the episode's
generator, in the order the MuJoCo path draws it (:func:`~vsg_sim.envs.sensing.noise_flip`).

Shapes: ``N`` objects of the pair, ``S`` start poses, ``X >= S + N`` states, ``T`` trajectory
rows of all drives together. State ``i < S`` is start pose ``i``.

Cost: ``(X - 1) * N`` simulated drives and the sensing reads per pair, about 0.3-1.5 s on one
core for the default data set's 12-44 objects: far more than one episode on the MuJoCo path
(one world build, a few drives). Tables pay when a pair comes again: :class:`TableCache`
keeps the most recent ``EnvConfig.table_cache_size`` pairs (default 64, about 1-3 MB each at
``max_objects=96``: under 200 MB).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vsg_sim.data.scene import Scene
from vsg_sim.envs.config import EnvConfig
from vsg_sim.envs.observation import EpisodeObjects
from vsg_sim.envs.pair_world import PairWorld
from vsg_sim.envs.robot import DriveResult
from vsg_sim.envs.sensing import Reading

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
PairKey = tuple[str, str, str]  # (scene id, prior id, realised id)


@dataclass(frozen=True)
class PairTables:
    """The precomputed episodes of one pair (plain arrays: no MuJoCo, picklable).

    Attributes:
        scene, prior_id, realised_id: the pair.
        object_ids: (N,) inspectable prior objects (action order).
        true_changed: (N,) ground truth.
        objects: the observation's per-object arrays.
        poses: (X, 3) rest pose x, y, yaw of each state; rows ``< S`` the start poses.
        facing: (X,) the object a state's rest pose faces (-1: a start pose).
        next_state: (X, N) state after inspecting object ``k`` from state ``i`` (-1: never
            asked, as object ``k`` from a state facing ``k``: it is visited already).
        distance, sim_time: (X, N) metres driven, simulated seconds.
        sim_steps: (X, N) physics steps.
        reached: (X, N) whether the drive reached its goal.
        traj_start, traj_len: (X, N) where each drive's trajectory lies in ``trajectories``.
        trajectories: (T, 3) every drive's x, y, yaw ticks, then its rest pose.
        readings: (X, N) object array of noise-free :class:`Reading` (None: never needed:
            ``sensing="object"`` reads only the faced object).
        observed, read_changed: (X, N) the readings' ``observed`` and ``true_changed`` (False
            where no reading) for the batched env.
        node_cells: (S, N + 1) prior-grid cells of the planning nodes of an episode from start
            ``s``: the start, then each object's viewpoint.
        node_rows: (S, N + 1, N + 1) grid distances from each node's cell to every node
            (Dijkstra rows, not symmetrised: what the observation reads).
        viewpoints: (N, 2) where each object is inspected from.
        line_of_sight: (N,) what :meth:`VSGChangeDetectionEnv.line_of_sight` returns.
        detectable: (S, N) what :meth:`VSGChangeDetectionEnv.detectable_changes` returns.
        build_seconds: wall time of the build.
    """

    scene: Scene
    prior_id: str
    realised_id: str
    object_ids: IntArray
    true_changed: BoolArray
    objects: EpisodeObjects
    poses: FloatArray
    facing: IntArray
    next_state: IntArray
    distance: FloatArray
    sim_time: FloatArray
    sim_steps: IntArray
    reached: BoolArray
    traj_start: IntArray
    traj_len: IntArray
    trajectories: FloatArray
    readings: NDArray[np.object_]
    observed: BoolArray
    read_changed: BoolArray
    node_cells: IntArray
    node_rows: FloatArray
    viewpoints: FloatArray
    line_of_sight: IntArray
    detectable: BoolArray
    build_seconds: float

    @property
    def num_objects(self) -> int:
        return len(self.object_ids)

    @property
    def num_starts(self) -> int:
        return int(self.node_cells.shape[0])

    @property
    def num_states(self) -> int:
        return int(self.poses.shape[0])

    @property
    def key(self) -> PairKey:
        return (self.scene.scene_id, self.prior_id, self.realised_id)

    def trajectory(self, state: int, k: int) -> FloatArray:
        """(K + 2, 3) the drive from ``state`` to object ``k``, then its rest pose."""
        a = int(self.traj_start[state, k])
        out: FloatArray = self.trajectories[a : a + int(self.traj_len[state, k])]
        return out

    def drive(self, state: int, k: int) -> DriveResult:
        """The drive from ``state`` to inspect object ``k``, as the MuJoCo path reports it
        (its trajectory ends with the rest pose of ``next_state[state, k]``)."""
        return DriveResult(
            distance=float(self.distance[state, k]),
            sim_steps=int(self.sim_steps[state, k]),
            sim_time=float(self.sim_time[state, k]),
            trajectory=self.trajectory(state, k),
            reached=bool(self.reached[state, k]),
        )

    def reading(self, state: int, j: int) -> Reading:
        """The noise-free reading of object ``j`` from ``state``'s rest pose."""
        r = self.readings[state, j]
        assert r is not None  # built for every object the sensing mode reads
        reading: Reading = r
        return reading

    def distance_matrix(self, start: int) -> FloatArray:
        """(N + 1, N + 1) the symmetrised grid distances of start ``start``'s nodes."""
        mat = self.node_rows[start]
        out: FloatArray = np.minimum(mat, mat.T)
        return out

    def nbytes(self) -> int:
        """Bytes of the arrays (the readings' objects counted at ~200 B each)."""
        arrays = [v for v in vars(self).values() if isinstance(v, np.ndarray)]
        readings = int(sum(r is not None for r in self.readings.ravel()))
        return int(sum(a.nbytes for a in arrays)) + 200 * readings


def build_tables(layout: PairWorld, config: EnvConfig) -> PairTables:
    """Drive and sense everything of ``layout``'s pair once (see the module docstring;
    ``config.episodic_drives`` must be on: the tables are of episodic drives)."""
    if not config.episodic_drives:
        raise ValueError("build_tables needs config.episodic_drives=True (episodic drives only)")
    t0 = time.perf_counter()
    n = layout.num_objects
    states = _explore_states(layout, config)
    drives = _DriveTables.of(states, n)
    sensed = _SensorTables.of(layout, config, states)
    cells, node_rows, detectable = _planning_nodes(layout, config)
    return PairTables(
        scene=layout.scene,
        prior_id=layout.prior_id,
        realised_id=layout.realised_id,
        object_ids=layout.object_ids.copy(),
        true_changed=layout.true_changed.copy(),
        objects=EpisodeObjects.of(layout),
        poses=np.array(states.poses, dtype=np.float64).reshape(states.count, 3),
        facing=np.array(states.facing, dtype=np.int64),
        next_state=drives.next_state,
        distance=drives.distance,
        sim_time=drives.sim_time,
        sim_steps=drives.sim_steps,
        reached=drives.reached,
        traj_start=drives.traj_start,
        traj_len=drives.traj_len,
        trajectories=drives.trajectories,
        readings=sensed.readings,
        observed=sensed.observed,
        read_changed=sensed.read_changed,
        node_cells=cells,
        node_rows=node_rows,
        viewpoints=np.array(
            [layout.inspection_xy(k, layout.plan_xy(), config) for k in range(n)]
        ).reshape(n, 2),
        line_of_sight=layout.line_of_sight(layout.plan_xy(), config),
        detectable=detectable,
        build_seconds=time.perf_counter() - t0,
    )


#: One drive found by the exploration: what it did and the state it ends in.
_Transition = tuple[DriveResult, int]


@dataclass
class _States:
    """The states the drives reach (lists while exploring; ``count`` is ``X``).

    Attributes:
        poses: each state's rest pose; the first ``starts`` are the start poses.
        facing: the object each state's rest pose faces (-1: a start pose).
        transitions: per state, per object, the drive inspecting it (None: never asked).
        starts: ``S``, the number of start poses.
    """

    poses: list[FloatArray]
    facing: list[int]
    transitions: list[list[_Transition | None]]
    starts: int

    @property
    def count(self) -> int:
        return len(self.poses)


def _explore_states(layout: PairWorld, config: EnvConfig) -> _States:
    """Drive from every state to every object, breadth-first over the states the drives
    discover (a new state per (stop cell, object faced)), starting from the start poses."""
    n = layout.num_objects
    starts = layout.start_poses
    states = _States([p.copy() for p in starts], [-1] * len(starts), [], len(starts))
    index: dict[tuple[int, int], int] = {}
    planner = layout.real_planner
    i = 0
    while i < len(states.poses):
        row: list[_Transition | None] = []
        for k in range(n):
            if states.facing[i] == k:  # k is visited once the base faces it: never asked
                row.append(None)
                continue
            drive, stop = layout.move(states.poses[i], k, config)
            cell = planner.grid.index(*planner.grid.cell_of(stop[:2]))
            key = (cell, k)
            if key not in index:
                index[key] = len(states.poses)
                states.poses.append(stop)
                states.facing.append(k)
            row.append((drive, index[key]))
        states.transitions.append(row)
        i += 1
    return states


@dataclass(frozen=True)
class _DriveTables:
    """The (X, N) drive arrays of :class:`PairTables` and their concatenated trajectories."""

    next_state: IntArray
    distance: FloatArray
    sim_time: FloatArray
    sim_steps: IntArray
    reached: BoolArray
    traj_start: IntArray
    traj_len: IntArray
    trajectories: FloatArray

    @classmethod
    def of(cls, states: _States, n: int) -> _DriveTables:
        x = states.count
        next_state = np.full((x, n), -1, np.int64)
        distance = np.full((x, n), np.nan)
        sim_time = np.full((x, n), np.nan)
        sim_steps = np.zeros((x, n), np.int64)
        reached = np.zeros((x, n), bool)
        traj_start = np.zeros((x, n), np.int64)
        traj_len = np.zeros((x, n), np.int64)
        chunks: list[FloatArray] = []
        offset = 0
        for i, row in enumerate(states.transitions):
            for k, entry in enumerate(row):
                if entry is None:
                    continue
                drive, ns = entry
                distance[i, k], sim_time[i, k] = drive.distance, drive.sim_time
                sim_steps[i, k], reached[i, k] = drive.sim_steps, drive.reached
                next_state[i, k] = ns
                traj_start[i, k], traj_len[i, k] = offset, len(drive.trajectory)
                chunks.append(drive.trajectory)
                offset += len(drive.trajectory)
        trajectories = np.concatenate(chunks) if chunks else np.zeros((0, 3))
        return cls(
            next_state, distance, sim_time, sim_steps, reached, traj_start, traj_len, trajectories
        )


@dataclass(frozen=True)
class _SensorTables:
    """The (X, N) noise-free readings of :class:`PairTables` from every reached rest pose."""

    readings: NDArray[np.object_]
    observed: BoolArray
    read_changed: BoolArray

    @classmethod
    def of(cls, layout: PairWorld, config: EnvConfig, states: _States) -> _SensorTables:
        """``sensing="viewpoint"`` reads every object, ``"object"`` only the faced one; the
        start poses are never sensed from (the base leaves them before its first reading)."""
        x, n = states.count, layout.num_objects
        readings = np.full((x, n), None, dtype=object)
        observed = np.zeros((x, n), bool)
        read_changed = np.zeros((x, n), bool)
        every = config.sensing == "viewpoint"
        for i in range(states.starts, x):
            origin = layout.sensor_origin(states.poses[i])
            for j in range(n) if every else (states.facing[i],):
                r: Reading = layout.sensor.read(origin, int(layout.prior_rows[j]))
                readings[i, j] = r
                observed[i, j], read_changed[i, j] = r.observed, r.true_changed
        return cls(readings, observed, read_changed)


def _planning_nodes(layout: PairWorld, config: EnvConfig) -> tuple[IntArray, FloatArray, BoolArray]:
    """Per start pose: the node cells, their Dijkstra rows and the detectable changes."""
    s_count, n = len(layout.start_poses), layout.num_objects
    cells = np.zeros((s_count, n + 1), np.int64)
    node_rows = np.zeros((s_count, n + 1, n + 1))
    detectable = np.zeros((s_count, n), bool)
    for s in range(s_count):
        start_xy = layout.start_poses[s, :2]
        cells[s] = layout.node_cells(start_xy, layout.plan_xy(), config)
        for a in range(n + 1):
            node_rows[s, a] = layout.prior_planner.from_goal(int(cells[s, a]))[0][cells[s]]
        detectable[s] = layout.detectable_changes(start_xy, layout.plan_xy(), config)
    return cells, node_rows, detectable


class TableCache:
    """An LRU of :class:`PairTables` by pair (``size`` pairs; the least recently used goes).

    Attributes:
        hits, misses: lookups so far.
        build_seconds: wall time spent building tables so far.
    """

    def __init__(self, size: int) -> None:
        if isinstance(size, bool) or not (isinstance(size, int) and size >= 1):
            raise ValueError(f"TableCache size must be an int >= 1, got {size!r}")
        self.size = size
        self._tables: OrderedDict[PairKey, PairTables] = OrderedDict()
        self.hits = 0
        self.misses = 0
        self.build_seconds = 0.0

    def get(self, key: PairKey, build: Callable[[], PairTables]) -> PairTables:
        """The tables of ``key``, from the cache or ``build()`` (then cached)."""
        hit = self._tables.get(key)
        if hit is not None:
            self.hits += 1
            self._tables.move_to_end(key)
            return hit
        self.misses += 1
        tables = build()
        self.build_seconds += tables.build_seconds
        self._tables[key] = tables
        while len(self._tables) > self.size:
            self._tables.popitem(last=False)
        return tables

    def __len__(self) -> int:
        return len(self._tables)

    def __contains__(self, key: object) -> bool:
        return key in self._tables


__all__ = ["PairKey", "PairTables", "TableCache", "build_tables"]
