"""Navigation: an occupancy grid, shortest collision-free paths, viewpoints, distance matrices.

* :func:`build_grid` rasterises the planar footprints of the obstacle objects of a
  :class:`~vsg_sim.envs.world.Placement`, inflated by the base radius (plus a clearance), and the room
  walls into an :class:`OccupancyGrid`. A free cell is a position the base's centre can occupy.
* :class:`GridPlanner` runs Dijkstra (``scipy.sparse.csgraph``) on the 8-connected free cells
  (no corner cutting), caches the result per goal cell, and turns a cell path into a short
  polyline by string pulling (shortcuts whose cells are all free).
* :func:`find_viewpoints` picks for each object a free, reachable cell from which at least one
  of its probe points is in sensing range and in line of sight (a :class:`~vsg_sim.envs.sensing.RayCaster`
  on a world built from the same map), closest to the object first.
* :meth:`GridPlanner.distance_matrix` gives the (K, K) driving distances between points
  (the start and the viewpoints) that planners use.

Grid cell ``(r, c)`` has its centre at ``origin + ((c + 0.5) * res, (r + 0.5) * res)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components, dijkstra

from vsg_sim.envs.sensing import RayCaster
from vsg_sim.envs.world import Placement, RoomBounds

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class NavConfig:
    """Grid and viewpoint options.

    Attributes:
        resolution: cell size (m).
        clearance: extra inflation beyond the base radius (m).
        range_margin: viewpoints keep probe points within ``margin * range`` (0..1].
        max_candidates: line-of-sight checks per object before giving up.
    """

    resolution: float = 0.1
    clearance: float = 0.05
    range_margin: float = 0.9
    max_candidates: int = 96

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and 0.01 <= self.resolution <= 1.0):
            raise ValueError(f"NavConfig.resolution must be in [0.01, 1] m, got {self.resolution}")
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise ValueError(f"NavConfig.clearance must be >= 0, got {self.clearance}")
        if not (0.0 < self.range_margin <= 1.0):
            raise ValueError(f"NavConfig.range_margin must be in (0, 1], got {self.range_margin}")
        if not (isinstance(self.max_candidates, int) and self.max_candidates >= 1):
            raise ValueError(
                f"NavConfig.max_candidates must be an int >= 1, got {self.max_candidates}"
            )


@dataclass(frozen=True)
class OccupancyGrid:
    """Free space of the base's centre. ``H`` rows (y), ``W`` columns (x).

    Attributes:
        origin: (2,) x, y of the grid's lower-left corner (m).
        resolution: cell size (m).
        free: (H, W) bool.
    """

    origin: FloatArray
    resolution: float
    free: BoolArray

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.free.shape[0]), int(self.free.shape[1]))

    def centres(self) -> FloatArray:
        """(H, W, 2) cell centres."""
        h, w = self.shape
        xs = self.origin[0] + (np.arange(w) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(h) + 0.5) * self.resolution
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], axis=-1)

    def cell_of(self, xy: FloatArray) -> tuple[int, int]:
        """(row, col) of the cell holding point (2,) ``xy``, clipped to the grid."""
        h, w = self.shape
        c = int(np.clip(math.floor((xy[0] - self.origin[0]) / self.resolution), 0, w - 1))
        r = int(np.clip(math.floor((xy[1] - self.origin[1]) / self.resolution), 0, h - 1))
        return r, c

    def centre_of(self, r: int, c: int) -> FloatArray:
        return self.origin + (np.array([c, r], dtype=np.float64) + 0.5) * self.resolution

    def index(self, r: int, c: int) -> int:
        return r * self.shape[1] + c

    def segment_free(self, a: FloatArray, b: FloatArray) -> bool:
        """Whether every cell the segment ``a``-``b`` passes (sampled at res / 3) is free."""
        n = max(2, math.ceil(float(np.linalg.norm(b - a)) / (self.resolution / 3.0)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = a[None, :] * (1 - t) + b[None, :] * t
        h, w = self.shape
        cols = np.floor((pts[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        rows = np.floor((pts[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        if (cols < 0).any() or (rows < 0).any() or (cols >= w).any() or (rows >= h).any():
            return False
        return bool(self.free[rows, cols].all())


def build_grid(
    placement: Placement, bounds: RoomBounds, inflation: float, resolution: float
) -> OccupancyGrid:
    """Rasterise the obstacles of ``placement`` and the room walls, inflated by ``inflation``."""
    lo, hi = bounds.lo, bounds.hi
    w = max(1, math.ceil((hi[0] - lo[0]) / resolution))
    h = max(1, math.ceil((hi[1] - lo[1]) / resolution))
    grid = OccupancyGrid(
        lo.astype(np.float64).copy(), float(resolution), np.ones((h, w), dtype=bool)
    )
    centres = grid.centres()
    free = grid.free
    cx, cy = centres[..., 0], centres[..., 1]
    free &= (cx - lo[0] >= inflation) & (hi[0] - cx >= inflation)
    free &= (cy - lo[1] >= inflation) & (hi[1] - cy >= inflation)
    if bounds.floor is not None:  # the base stays on the scan's floor
        fc, fh, fyaw = bounds.floor
        dx, dy = cx - fc[0], cy - fc[1]
        ca, sa = math.cos(fyaw), math.sin(fyaw)
        free &= np.abs(ca * dx + sa * dy) <= fh[0] - inflation
        free &= np.abs(-sa * dx + ca * dy) <= fh[1] - inflation
    ctr, half, yaw = placement.footprints()
    for k in np.flatnonzero(placement.obstacle):
        reach = float(np.hypot(*half[k])) + inflation
        c0 = max(0, math.floor((ctr[k, 0] - reach - lo[0]) / resolution))
        c1 = min(w, math.ceil((ctr[k, 0] + reach - lo[0]) / resolution) + 1)
        r0 = max(0, math.floor((ctr[k, 1] - reach - lo[1]) / resolution))
        r1 = min(h, math.ceil((ctr[k, 1] + reach - lo[1]) / resolution) + 1)
        if c0 >= c1 or r0 >= r1:
            continue
        dx = cx[r0:r1, c0:c1] - ctr[k, 0]
        dy = cy[r0:r1, c0:c1] - ctr[k, 1]
        ca, sa = math.cos(yaw[k]), math.sin(yaw[k])
        u = np.abs(ca * dx + sa * dy) - half[k, 0]
        v = np.abs(-sa * dx + ca * dy) - half[k, 1]
        dist = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
        free[r0:r1, c0:c1] &= dist > inflation
    return grid


_NEIGHBOURS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)))


def grid_graph(grid: OccupancyGrid) -> sp.csr_matrix:
    """The symmetric (H*W, H*W) CSR graph of 8-connected free cells (edge weights in metres)."""
    h, w = grid.shape
    free = grid.free
    rs, cs = np.nonzero(free)
    src, dst, wt = [], [], []
    for dr, dc, cost in _NEIGHBOURS:
        r2, c2 = rs + dr, cs + dc
        ok = (r2 >= 0) & (r2 < h) & (c2 >= 0) & (c2 < w)
        r1, c1, r2, c2 = rs[ok], cs[ok], r2[ok], c2[ok]
        ok = free[r2, c2]
        if dr and dc:
            ok &= free[r1, c2] & free[r2, c1]  # no corner cutting
        a, b = r1[ok] * w + c1[ok], r2[ok] * w + c2[ok]
        src += [a, b]
        dst += [b, a]
        wt += [np.full(len(a), cost * grid.resolution)] * 2
    n = h * w
    if not src:
        return sp.csr_matrix((n, n))
    return sp.csr_matrix(
        (np.concatenate(wt), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
    )


@dataclass
class GridPlanner:
    """Shortest paths on one occupancy grid, with per-goal Dijkstra results cached."""

    grid: OccupancyGrid
    graph: sp.csr_matrix = field(init=False, repr=False)
    labels: IntArray = field(init=False, repr=False)
    centres: FloatArray = field(init=False, repr=False)  # (H*W, 2) cell centres
    _cache: dict[int, tuple[FloatArray, IntArray]] = field(
        init=False, repr=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        self.graph = grid_graph(self.grid)
        self.centres = self.grid.centres().reshape(-1, 2)
        _, labels = connected_components(self.graph, directed=False)
        labels = labels.astype(np.int64)
        labels[~self.grid.free.ravel()] = -1
        self.labels = labels

    # -- cells ----------------------------------------------------------------------------------
    def nearest_free(self, xy: FloatArray, component: int | None = None) -> int | None:
        """Index of the free cell nearest to ``xy`` (in ``component`` if given), or None."""
        ok = self.labels >= 0 if component is None else self.labels == component
        if not ok.any():
            return None
        cells = np.flatnonzero(ok)
        centres = self.centres[cells]
        return int(cells[np.argmin(np.sum((centres - xy) ** 2, axis=1))])

    def largest_component(self) -> int:
        valid = self.labels[self.labels >= 0]
        if len(valid) == 0:
            raise ValueError("the occupancy grid holds no free cell: the room is too cluttered")
        return int(np.bincount(valid).argmax())

    def cell_xy(self, index: int) -> FloatArray:
        w = self.grid.shape[1]
        return self.grid.centre_of(index // w, index % w)

    # -- paths ----------------------------------------------------------------------------------
    def from_goal(self, goal: int) -> tuple[FloatArray, IntArray]:
        """(H*W,) distances to cell ``goal`` and predecessors towards it (cached)."""
        hit = self._cache.get(goal)
        if hit is None:
            dist, pred = dijkstra(self.graph, directed=True, indices=goal, return_predecessors=True)
            hit = (dist, pred.astype(np.int64))
            self._cache[goal] = hit
        return hit

    def path(self, start_xy: FloatArray, goal: int) -> FloatArray | None:
        """A smoothed polyline (W, 2) from ``start_xy`` to the centre of cell ``goal``, or None.

        The start is snapped to the nearest free cell of the goal's component when it is not free.
        """
        dist, pred = self.from_goal(goal)
        r, c = self.grid.cell_of(start_xy)
        s = self.grid.index(r, c)
        if not math.isfinite(dist[s]):
            near = self.nearest_free(start_xy, int(self.labels[goal]))
            if near is None:
                return None
            s = near
        cells = [s]
        while cells[-1] != goal:
            nxt = int(pred[cells[-1]])
            if nxt < 0:
                return None
            cells.append(nxt)
        idx = np.array(cells)
        # keep the corners of the cell path only (straight runs add nothing to string pulling)
        if len(idx) > 2:
            step = np.diff(idx)
            keep = np.concatenate([[True], step[1:] != step[:-1], [True]])
            idx = idx[keep]
        pts = np.concatenate([np.asarray(start_xy, dtype=np.float64)[None, :2], self.centres[idx]])
        return self._pull(pts)

    def _pull(self, pts: FloatArray) -> FloatArray:
        """String pulling: from each anchor go straight to the farthest point before the first
        point that a free segment cannot reach (segments checked in one vectorised batch)."""
        out = [pts[0]]
        i, n = 0, len(pts)
        while i < n - 1:
            ok = self._segments_free(pts[i], pts[i + 1 :])
            bad = np.flatnonzero(~ok)
            j = i + 1 + (int(bad[0]) - 1 if len(bad) else len(ok) - 1)
            if j <= i:  # a start off the free cells: step onto the grid path
                j = i + 1
            out.append(pts[j])
            i = j
        return np.array(out)

    def _segments_free(self, a: FloatArray, bs: FloatArray) -> BoolArray:
        """(K,) whether each segment ``a``-``bs[k]`` crosses free cells only (sampled at res / 3)."""
        g = self.grid
        length = np.linalg.norm(bs - a, axis=1)
        n = max(2, math.ceil(float(length.max()) / (g.resolution / 2.0)) + 1)
        t = np.linspace(0.0, 1.0, n)[None, :, None]
        pts = a[None, None, :] + (bs - a)[:, None, :] * t  # (K, n, 2)
        h, w = g.shape
        cols = np.floor((pts[..., 0] - g.origin[0]) / g.resolution).astype(np.int64)
        rows = np.floor((pts[..., 1] - g.origin[1]) / g.resolution).astype(np.int64)
        inside = (cols >= 0) & (rows >= 0) & (cols < w) & (rows < h)
        free = np.zeros(cols.shape, dtype=bool)
        free[inside] = g.free[rows[inside], cols[inside]]
        out: BoolArray = np.all(free, axis=1)
        return out

    def distance_matrix(self, cells: IntArray) -> FloatArray:
        """(K, K) grid driving distances between ``cells`` (inf where unreachable)."""
        cells = np.asarray(cells, dtype=np.int64)
        rows = [self.from_goal(int(c))[0][cells] for c in cells]
        mat = np.array(rows, dtype=np.float64).reshape(len(cells), len(cells))
        return np.minimum(mat, mat.T)


@dataclass(frozen=True)
class Viewpoint:
    """Where the base inspects one object from.

    Attributes:
        cell: free grid cell index.
        xy: (2,) its centre.
        visible: probe points in line of sight (0: no line of sight found, nearest cell used).
        in_range: probe points in range from there.
    """

    cell: int
    xy: FloatArray
    visible: int
    in_range: int


def find_viewpoint(
    planner: GridPlanner,
    caster: RayCaster,
    row: int,
    sensor_height: float,
    floor_z: float,
    sensor_range: float,
    config: NavConfig,
    component: int,
) -> Viewpoint | None:
    """The viewpoint of placement row ``row`` (see the module docstring), None if unreachable."""
    placement = caster.world.placement
    probes = placement.probes_of(row)
    reach = config.range_margin * sensor_range
    lo, hi = probes[:, :2].min(axis=0) - reach, probes[:, :2].max(axis=0) + reach
    ok = planner.labels == component
    cells = np.flatnonzero(ok)
    if len(cells) == 0:
        return None
    near_box = np.all((planner.centres[cells] >= lo) & (planner.centres[cells] <= hi), axis=1)
    if near_box.any():
        cells = cells[near_box]
    centres = planner.centres[cells]
    eye = np.concatenate([centres, np.full((len(cells), 1), floor_z + sensor_height)], axis=1)
    d = np.linalg.norm(eye[:, None, :] - probes[None, :, :], axis=2)  # (C, P)
    dmin = d.min(axis=1)
    order = np.argsort(dmin, kind="stable")
    order = order[dmin[order] <= reach][: config.max_candidates]
    best: Viewpoint | None = None
    need = 1 if len(probes) <= 1 else 2
    for k in order:
        seen, near = caster.visible_probes(eye[k], row, reach)
        if seen and (best is None or seen > best.visible):
            best = Viewpoint(int(cells[k]), centres[k].copy(), seen, near)
        if seen >= min(need, near):
            return best
    if best is not None:
        return best
    k = int(np.argmin(dmin))
    return Viewpoint(int(cells[k]), centres[k].copy(), 0, int((d[k] <= reach).sum()))
