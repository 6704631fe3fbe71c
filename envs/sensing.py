"""The change sensor: line-of-sight queries against the simulated world, and change decisions.

Two layers, as in dm_control's split of physics from task logic:

* :class:`RayCaster` is the physics query. It casts rays with ``mujoco.mj_multiRay`` from a
  point against the object and wall geoms of one world (geom group 0) and says which object
  each ray hit. It knows nothing about changes.
* :class:`ChangeSensor` decides, for one object of the PRIOR map, what the base can tell from
  its current sensor position in the REALISED (simulated) world. It aims rays at the object's
  probe points *where the map says the object is* (all within ``range`` of the sensor):

  - a ray that hits the same instance's body sees the object **present**; its pose and state are
    then read from the realised world: **moved** when its box centre is more than ``epsilon``
    from the prior centre, **state changed** when both scans carry a state and the sets differ;
  - a ray that hits something else before it enters the prior box is **blocked** (occluded);
  - a ray that reaches the prior box without meeting the object sees the spot **empty**. The
    sensor then looks for the same instance at its realised position (rays at its realised
    probe points in range): seen there, it has **moved**; not seen, it is **missing** (removed,
    or moved out of sight), which is a change too.

  An object with every ray blocked or out of range is **not observed**: no decision.
  An optional noise model flips observed decisions with seeded false positive / false negative
  rates, drawn from the ``numpy.random.Generator`` passed to :meth:`ChangeSensor.sense`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from numpy.typing import NDArray

from vsg_sim.envs.world import SENSOR_GEOMGROUP, Placement, World

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

NO_HIT = -1
#: ``RayCaster.cast`` row of a ray that hit a geom that is not an object (a wall).
NOT_AN_OBJECT = -2


@dataclass(frozen=True)
class SensorConfig:
    """The change sensor.

    Attributes:
        range: maximal distance from the sensor to a probe point (m).
        epsilon: a centre displacement above this is a position change (m); matches
            :class:`vsg_sim.data.labels.LabelConfig`'s default.
        false_positive_rate: probability that an observed unchanged object is reported changed.
        false_negative_rate: probability that an observed changed object is reported unchanged.
        hit_tolerance: slack when comparing ray hit distances (m).
    """

    range: float = 2.0
    epsilon: float = 0.1
    false_positive_rate: float = 0.0
    false_negative_rate: float = 0.0
    hit_tolerance: float = 0.03

    def __post_init__(self) -> None:
        for name in ("range", "epsilon", "hit_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SensorConfig.{name} must be a positive number, got {v!r}")
        for name in ("false_positive_rate", "false_negative_rate"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, int | float) and 0.0 <= v <= 1.0):
                raise ValueError(f"SensorConfig.{name} must be a number in [0, 1], got {v!r}")

    @property
    def noisy(self) -> bool:
        return self.false_positive_rate > 0.0 or self.false_negative_rate > 0.0


class RayCaster:
    """Rays from one point against the object and wall geoms of ``world`` (physics only).

    Args:
        world: a compiled world.
        exclude_body: a body the rays pass through (the base), -1 for none.
    """

    def __init__(self, world: World, exclude_body: int = -1) -> None:
        self.world = world
        self.exclude_body = int(exclude_body)
        self._geomgroup = SENSOR_GEOMGROUP.copy()
        # placement row of every geom; walls are group-0 geoms that belong to no object
        self._geom_row = world.geom_object.copy()
        self._geom_row[self._geom_row < 0] = NOT_AN_OBJECT

    def cast(
        self, origin: FloatArray, targets: FloatArray, cutoff: float = math.inf
    ) -> tuple[IntArray, FloatArray, FloatArray]:
        """Cast rays from (3,) ``origin`` towards (P, 3) ``targets``.

        Returns:
            rows: (P,) int64 placement row of the object hit, ``NOT_AN_OBJECT`` for a wall,
                ``NO_HIT`` when the ray met nothing (within ``cutoff``).
            hit_dist: (P,) float64 distance to the hit (inf: no hit), m.
            target_dist: (P,) float64 distance to each target, m.
        """
        origin = np.ascontiguousarray(origin, dtype=np.float64)
        delta = np.asarray(targets, dtype=np.float64) - origin
        target_dist = np.linalg.norm(delta, axis=1)
        n = len(delta)
        if n == 0:
            return np.zeros(0, np.int64), np.zeros(0), target_dist
        vec = np.ascontiguousarray(delta / np.maximum(target_dist, 1e-9)[:, None]).ravel()
        geomid = np.empty(n, dtype=np.int32)
        dist = np.empty(n, dtype=np.float64)
        cut = float(cutoff) if math.isfinite(cutoff) else 1e6
        w = self.world
        mujoco.mj_multiRay(
            w.model,
            w.data,
            origin,
            vec,
            self._geomgroup,
            1,
            self.exclude_body,
            geomid,
            dist,
            None,
            n,
            cut,
        )
        hit = geomid >= 0
        rows = np.full(n, NO_HIT, dtype=np.int64)
        rows[hit] = self._geom_row[geomid[hit]]
        hit_dist = np.where(hit, dist, np.inf)
        return rows, hit_dist, target_dist

    def visible_probes(
        self, origin: FloatArray, row: int, max_range: float, tolerance: float = 0.03
    ) -> tuple[int, int]:
        """(probes of object ``row`` in line of sight, probes within ``max_range``).

        A probe is in line of sight when its ray hits the object itself, or nothing before the
        ray enters the object's box, or only a box that encloses the probe (a pillow inside a
        bed's box: on a map of boxes, the bed's box does not hide it).
        """
        p = self.world.placement
        probes = p.probes_of(row)
        d = np.linalg.norm(probes - origin, axis=1)
        near = probes[d <= max_range]
        if len(near) == 0:
            return 0, 0
        rows, hit, target = self.cast(origin, near, max_range + 1.0)
        dirs = (near - origin) / np.maximum(target, 1e-9)[:, None]
        entry = slab_entry(origin, dirs, p.centroids[row], p.frames[row], p.extents[row] / 2.0)
        ok = (rows == row) | ~(hit < entry - tolerance)
        other = ~ok & (rows >= 0)
        if other.any():
            r = rows[other]
            local = np.einsum("nji,nj->ni", p.frames[r], near[other] - p.centroids[r])
            inside = np.all(np.abs(local) <= p.extents[r] / 2.0 + tolerance, axis=1)
            ok[np.flatnonzero(other)[inside]] = True
        return int(ok.sum()), len(near)


@dataclass(frozen=True)
class Reading:
    """What the sensor reported about one prior-map object from one position.

    Attributes:
        instance_id: the object.
        observed: some ray reached where the map puts it (or it was seen elsewhere).
        present: the object itself was seen (at its prior place or elsewhere).
        moved: seen with its box centre more than epsilon from the prior centre.
        state_changed: seen, both scans carry a state, and the state sets differ.
        missing: the prior place was seen empty and the object was not seen elsewhere.
        changed: the reported decision (after noise); ``False`` when not observed.
        true_changed: the decision before noise.
        displacement: distance between prior and realised centres when seen, else nan (m).
        rays_seen, rays_blocked, rays_empty: rays at the prior place by outcome.
    """

    instance_id: int
    observed: bool
    present: bool
    moved: bool
    state_changed: bool
    missing: bool
    changed: bool
    true_changed: bool
    displacement: float
    rays_seen: int
    rays_blocked: int
    rays_empty: int


def slab_entry(
    origin: FloatArray, dirs: FloatArray, centre: FloatArray, frame: FloatArray, half: FloatArray
) -> FloatArray:
    """(P,) distance along unit rays ``dirs`` (P, 3) at which they enter an oriented box (inf: miss)."""
    o = (origin - centre) @ frame  # box-local origin (3,)
    d = dirs @ frame  # (P, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (-half - o) * inv
        t2 = (half - o) * inv
    parallel = np.abs(d) < 1e-12  # a ray parallel to a slab: inside it always, outside never
    inside = np.abs(o) <= half
    t1 = np.where(parallel, np.where(inside, -np.inf, np.inf), t1)
    t2 = np.where(parallel, np.inf, t2)
    t_near = np.minimum(t1, t2).max(axis=1)
    t_far = np.maximum(t1, t2).min(axis=1)
    entry = np.maximum(t_near, 0.0)
    return np.where(t_far >= entry, entry, np.inf)


class ChangeSensor:
    """Decides what changed about prior-map objects, from the realised world the base is in.

    Args:
        world: the simulated (realised) world, with the base.
        prior: the prior map's objects, in the same frame.
        config: range, epsilon and noise.
        exclude_body: the base's body id (rays pass through the base).
    """

    def __init__(
        self, world: World, prior: Placement, config: SensorConfig, exclude_body: int
    ) -> None:
        self.world = world
        self.prior = prior
        self.config = config
        self.caster = RayCaster(world, exclude_body)
        real_rows = world.placement.row_of()
        #: prior row -> realised row of the same instance (-1: not in the realised world)
        self.realised_row = np.array(
            [real_rows.get(int(i), -1) for i in prior.instance_ids], dtype=np.int64
        )
        # realised centres read from the simulation once (the objects are static bodies)
        self._real_centres = world.data.xpos[world.object_body].copy()

    def sense(
        self, origin: FloatArray, row: int, rng: np.random.Generator | None = None
    ) -> Reading:
        """Sense prior object ``row`` from (3,) sensor position ``origin``: :meth:`read`, then
        :func:`apply_noise` (``rng`` draws the noise; required when the rates are non-zero)."""
        return apply_noise(self.read(origin, row), self.config, rng)

    def read(self, origin: FloatArray, row: int) -> Reading:
        """The noise-free reading of prior object ``row`` from (3,) ``origin`` (physics only:
        the table-driven env precomputes these and draws the noise at step time)."""
        cfg, p = self.config, self.prior
        iid = int(p.instance_ids[row])
        real = int(self.realised_row[row])
        probes = p.probes_of(row)
        d = np.linalg.norm(probes - origin, axis=1)
        probes = probes[d <= cfg.range]
        seen = blocked = empty = 0
        if len(probes):
            rows, hit, target = self.caster.cast(origin, probes, cfg.range + 1.0)
            dirs = (probes - origin) / np.maximum(target, 1e-9)[:, None]
            entry = slab_entry(origin, dirs, p.centroids[row], p.frames[row], p.extents[row] / 2.0)
            is_seen = (rows == real) & (real >= 0) & (hit <= target + cfg.hit_tolerance)
            is_blocked = ~is_seen & np.isfinite(hit) & (hit < entry - cfg.hit_tolerance)
            seen = int(is_seen.sum())
            blocked = int(is_blocked.sum())
            empty = len(probes) - seen - blocked
        present = seen > 0
        if not present and empty > 0 and real >= 0:
            found, _ = self.caster.visible_probes(origin, real, cfg.range)
            present = found > 0
        observed = present or empty > 0
        moved = state_changed = False
        displacement = math.nan
        if present:
            displacement = float(np.linalg.norm(self._real_centres[real] - p.centroids[row]))
            moved = displacement > cfg.epsilon
            s_prior, s_real = p.states[row], self.world.placement.states[real]
            state_changed = bool(s_prior) and bool(s_real) and s_prior != s_real
        missing = observed and not present
        true_changed = observed and (missing or moved or state_changed)
        return Reading(
            instance_id=iid,
            observed=observed,
            present=present,
            moved=moved,
            state_changed=state_changed,
            missing=missing,
            changed=true_changed,
            true_changed=true_changed,
            displacement=displacement,
            rays_seen=seen,
            rays_blocked=blocked,
            rays_empty=empty,
        )


def noise_flip(
    observed: bool, true_changed: bool, config: SensorConfig, rng: np.random.Generator | None
) -> bool:
    """The reported decision of one reading: one uniform draw from ``rng`` when the reading
    was observed and the sensor is noisy (no draw otherwise: the draw order is part of an
    episode, and both env backends follow it)."""
    if not (observed and config.noisy):
        return true_changed
    if rng is None:
        raise ValueError("ChangeSensor.sense: a noisy sensor needs an rng (numpy Generator)")
    u = float(rng.random())
    if true_changed:
        return not u < config.false_negative_rate
    return u < config.false_positive_rate


def apply_noise(reading: Reading, config: SensorConfig, rng: np.random.Generator | None) -> Reading:
    """``reading`` with its reported ``changed`` after the noise model (see :func:`noise_flip`)."""
    changed = noise_flip(reading.observed, reading.true_changed, config, rng)
    return reading if changed == reading.changed else replace(reading, changed=changed)
