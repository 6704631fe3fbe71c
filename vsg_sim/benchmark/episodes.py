"""The episode loop: one planner on one (pair, n) trial in the simulated robot.

:class:`WorkerContext` is everything one process needs and builds once (the env, the DeltaVSG
predictor, the generator's ground truth, the class rates); :func:`run_pair` runs every
(n, planner) episode of one :class:`~vsg_sim.benchmark.config.PairJob` in it and returns plain
:class:`~vsg_sim.benchmark.config.EpisodeResult` records. Nothing here knows how jobs are
distributed (see :mod:`vsg_sim.benchmark.executor`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.benchmark.config import (
    MODEL_PLANNERS,
    BenchmarkConfig,
    BenchmarkError,
    EpisodeResult,
    PairJob,
    load_external_planners,
)
from vsg_sim.benchmark.protocol import (
    UNREACHABLE_COST,
    counted_changes,
    counted_probabilities,
    straight_line_matrix,
    target_centroid_matrix,
)
from vsg_sim.data.labels import pair_labels

if TYPE_CHECKING:
    from vsg_sim.planners import PlanningProblem

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


#: 3DSSG predicates that say an object rests on, in or at another (its support).
SUPPORT_PREDICATES = ("standing on", "lying on", "inside", "hanging on", "attached to")


def support_indices(scan: Any, ids: NDArray[np.int64], taxonomy: Any) -> NDArray[np.int64]:
    """(N,) for each object of ``ids`` the index in ``ids`` of its support in ``scan``'s
    relationships (the first support predicate listed for it), -1 for none among ``ids``."""
    rel = scan.relationships
    preds = np.array([taxonomy.relationship_id(p) for p in SUPPORT_PREDICATES])
    pos = {int(i): k for k, i in enumerate(ids)}
    out = np.full(len(ids), -1, dtype=np.int64)
    for sub, obj, pred in zip(rel.subjects, rel.objects, rel.predicates, strict=True):
        k, j = pos.get(int(sub)), pos.get(int(obj))
        if k is not None and j is not None and out[k] < 0 and j != k and int(pred) in preds:
            out[k] = j
    return out


def episode_seed(config: BenchmarkConfig, job: PairJob, n: int) -> int:
    """The seed of every planner's episode on trial (pair, n): one start pose for all."""
    return config.seed * 1_000_003 + job.index * 101 + n


class WorkerContext:
    """Everything one process needs: the env, the model, the ground truth (built once).

    Args:
        config: the run's options.
        root: the data set root (resolved).
        class_rates: (C, 3) per-class change rates of the training split.
        activity_weights: (K,) the adaptive planner's activity prior (training split), or
            ``None``.
    """

    def __init__(
        self,
        config: BenchmarkConfig,
        root: str,
        class_rates: np.ndarray,
        activity_weights: np.ndarray | None = None,
    ) -> None:
        import vsg_sim.envs  # noqa: F401  (registers the env)
        from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
        from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT, Predictor
        from vsg_sim.synth import GROUND_TRUTH_FILE, load_ground_truth

        self.config = config
        self.protocol = config.protocol
        # the env reads its split of the folder and the synthetic sidecar's scan transforms
        extra: dict[str, Any] = {}
        if config.protocol.sensing == "viewpoint":
            extra["sensing"] = "viewpoint"
        try:
            self.env = VSGChangeDetectionEnv(
                root, split=config.split, max_objects=256, cache_size=0, **extra
            )
        except TypeError as exc:  # an env without the option
            raise BenchmarkError(
                f"sensing 'viewpoint' needs the env's EnvConfig(sensing='viewpoint'): {exc}"
            ) from None
        self.dataset = self.env.dataset
        self.predictor = (
            Predictor.from_checkpoint(config.checkpoint or DEFAULT_CHECKPOINT)
            if MODEL_PLANNERS & set(config.planners)
            else None
        )
        # the generator's true probabilities, on synthetic data only (a broken sidecar raises)
        self.truth: Any = (
            load_ground_truth(root) if (Path(root) / GROUND_TRUTH_FILE).exists() else None
        )
        self.class_rates = counted_probabilities(class_rates, config.protocol)
        self.activity_weights = activity_weights
        self._transforms: dict[str, FloatArray] = (
            {t.rescan_id: t.transform for t in self.truth} if self.truth is not None else {}
        )
        self._predicted: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._pairs: dict[int, PairData] = {}

    def predicted(self, scan_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(ids, (N, 3) probabilities) of DeltaVSG on a prior scan (cached)."""
        if scan_id not in self._predicted:
            if self.predictor is None:
                raise RuntimeError("no model loaded")
            scan = self.dataset.scene_of_scan(scan_id).scan(scan_id)
            vsg = self.predictor.predict(scan)
            self._predicted[scan_id] = (vsg.instance_ids, vsg.probabilities)
        return self._predicted[scan_id]

    def pair_data(self, job: PairJob) -> PairData:
        """What the protocol needs of the pair (after ``env.reset`` on it; cached)."""
        if job.index not in self._pairs:
            self._pairs[job.index] = _pair_data(self, job)
        return self._pairs[job.index]

    def true_probabilities(self, job: PairJob, ids: np.ndarray) -> np.ndarray:
        """(N, 3) the generator's true probabilities of the pair's objects ``ids``."""
        if self.truth is None:
            raise BenchmarkError(
                "vsg_true_prob needs the generator's ground truth (synthetic_ground_truth.json); "
                "this data set has none: leave the planner out"
            )
        t = self.truth.pair(job.prior_id, job.realised_id)
        return np.asarray(t.probabilities)[np.searchsorted(t.instance_ids, ids)]


@dataclass(frozen=True)
class PairData:
    """Per-pair facts of the protocol, rows in the env's object order (``N`` objects).

    Attributes:
        counted: (N,) bool, the object has a change of a kind that counts (labels).
        target_centroids: (N, 3) the objects' centroids in the realised scan, in the prior
            frame (the prior centroid for objects the realised scan lacks).
        supports: (N,) index among the objects of each one's support in the prior map (-1:
            none), :func:`support_indices`.
    """

    counted: BoolArray
    target_centroids: FloatArray
    supports: NDArray[np.int64]


def _pair_data(context: WorkerContext, job: PairJob) -> PairData:
    from vsg_sim.envs.change_detection import pair_transform

    env = context.env
    scene = env.scene
    ids = env.object_ids
    prior = scene.scan(job.prior_id).objects
    rows = np.searchsorted(prior.instance_ids, ids)
    lab = pair_labels(scene, job.prior_id, job.realised_id, env.config.labels)
    counted = counted_changes(lab.y, lab.mask, context.protocol)[rows]
    target = prior.centroids[rows].copy()
    real = scene.scan(job.realised_id).objects
    t = pair_transform(scene, job.prior_id, job.realised_id, context._transforms, "identity")
    real_c = real.centroids @ t[:3, :3].T + t[:3, 3]
    pos = np.searchsorted(real.instance_ids, ids)
    pos = np.minimum(pos, max(len(real.instance_ids) - 1, 0))
    present = real.instance_ids[pos] == ids if len(real.instance_ids) else np.zeros(len(ids), bool)
    target[present] = real_c[pos[present]]
    supports = support_indices(scene.scan(job.prior_id), ids, env.taxonomy)
    return PairData(counted=counted, target_centroids=target, supports=supports)


def run_pair(context: WorkerContext, job: PairJob) -> list[EpisodeResult]:
    """Every (n, planner) episode of one pair, in the order n, then the config's planners."""
    out = []
    for n in job.n_values:
        seed = episode_seed(context.config, job, n)
        for planner in context.config.planners:
            out.append(run_episode(context, job, n, planner, seed))
    return out


def planning_matrices(
    context: WorkerContext, data: PairData, start_xy: FloatArray
) -> tuple[FloatArray, FloatArray | None]:
    """(N + 1, N + 1) planning distances and the charge matrix (``None``: the driven metres)."""
    env = context.env
    protocol = context.protocol
    if protocol.metric == "driven":
        dist = env.distance_matrix()
        # unreachable viewpoints: a large finite cost keeps the matrix valid and the object last
        return np.where(np.isfinite(dist), dist, UNREACHABLE_COST), None
    if protocol.metric == "euclidean":
        points = env.viewpoints()
    else:  # centroid2d on the prior map
        prior = env.prior_scan.objects
        points = prior.centroids[np.searchsorted(prior.instance_ids, env.object_ids), :2]
    plan = straight_line_matrix(np.vstack([start_xy[None, :2], points]))
    if protocol.charge == "target_centroids":
        return plan, target_centroid_matrix(start_xy, data.target_centroids)
    return plan, plan


def env_planning_problem(
    env: Any,
    distances: FloatArray,
    n: int,
    change_probs: FloatArray | None,
    seed: int,
    supports: NDArray[np.int64] | None = None,
) -> PlanningProblem:
    """The :class:`~vsg_sim.planners.PlanningProblem` of the env's current episode.

    Args:
        env: a reset ``VSGChangeDetectionEnv`` (its objects, in action order, and prior scan).
        distances: (N + 1, N + 1) what tours are planned on; row/column 0 the start.
        change_probs: (N, 3) the planner's change probabilities, or None.
        supports: (N,) support indices (see ``PlanningProblem``), or None.
    """
    from vsg_sim.planners import PlanningProblem

    ids = env.object_ids
    prior = env.prior_scan.objects
    rows = np.searchsorted(prior.instance_ids, ids)
    return PlanningProblem(
        instance_ids=ids,
        class_ids=prior.class_ids[rows],
        centroids=prior.centroids[rows],
        structural=np.zeros(len(ids), dtype=bool),
        distances=distances,
        n_changes=n,
        change_probs=change_probs,
        has_state=prior.has_state()[rows],
        labels=tuple(prior.labels[int(r)] for r in rows),
        rng=np.random.default_rng(seed),
        supports=supports,
    )


def run_episode(
    context: WorkerContext, job: PairJob, n: int, planner_name: str, seed: int
) -> EpisodeResult:
    """One planner on trial (pair, n), from the start pose drawn by ``seed``.

    The loop asks the planner for a target, inspects it as the protocol says (the env drives
    and senses, or the labels are read), charges the leg, and tells the planner whether the
    inspection found a change that counts (for every object sensed), until n were found.
    """
    from vsg_sim.planners import GroundTruth, Observation, make_planner
    from vsg_sim.planners.tsp import TspConfig

    t0 = time.perf_counter()
    env = context.env
    protocol = context.protocol
    # the env counts every change; the episode ends when n changes THAT COUNT were found
    env.reset(
        seed=seed,
        options={"scene_id": job.scene_id, "pair": (job.prior_id, job.realised_id), "n": None},
    )
    data = context.pair_data(job)
    ids = env.object_ids
    start_xy = np.asarray(env.robot_pose[:2], dtype=np.float64)
    dist, charge = planning_matrices(context, data, start_xy)
    kwargs: dict[str, Any] = {}
    probs = None
    if planner_name in MODEL_PLANNERS:
        pid, p = context.predicted(job.prior_id)
        probs = counted_probabilities(p[np.searchsorted(pid, ids)], protocol)
    if planner_name == "adaptive_activity":
        kwargs["activity_weights"] = context.activity_weights
    elif planner_name == "class_prior":
        kwargs["class_rates"] = context.class_rates
    true_probs = None
    if planner_name in ("vsg_true_prob", "expected_distance_true_prob"):
        true_probs = counted_probabilities(context.true_probabilities(job, ids), protocol)
    problem = env_planning_problem(env, dist, n, probs, seed, supports=data.supports)
    load_external_planners((planner_name,))  # spawned workers import the hook themselves
    # reproducible tours: the same seed gives the same numbers on any machine
    planner = make_planner(
        planner_name, tsp_config=TspConfig(deterministic=True, seed=seed), **kwargs
    )
    if planner.reads_ground_truth:
        findable = data.counted.copy()
        if protocol.sensing != "label":
            findable &= env.detectable_changes()
        planner.reset(problem, ground_truth=GroundTruth(changed=findable, true_probs=true_probs))
    else:
        planner.reset(problem)
    inspect = _EnvInspector(env, data) if protocol.steps_env else None
    points = _trajectory_points(env, protocol.metric, start_xy, data)
    visited = np.zeros(len(ids), dtype=bool)
    changed = np.zeros(len(ids), dtype=bool)
    node = 0
    to_change: list[float] = []
    traj: list[tuple[float, float, float]] = [] if inspect else [points[0]]
    steps = sim_steps = false = 0
    total = 0.0
    success = False
    while True:
        obs = Observation(node, visited, changed, total)
        target = planner.next_target(obs)
        if target is None:
            break
        target = int(target)
        steps += 1
        ended = False
        if inspect is not None:
            leg, sensed, ended = inspect.step(target)
            traj.extend(inspect.trajectory)
            sim_steps, false = inspect.sim_steps, inspect.false_detections
            if protocol.sensing == "label":  # the base drove; the labels say what changed
                sensed, false = [(target, True)], 0
        else:
            leg, sensed = 0.0, [(target, True)]
            traj.append(points[target + 1])
        if charge is not None:
            leg = float(charge[node, target + 1])
        total += leg
        visited = visited.copy()
        changed = changed.copy()
        for j, reported in sensed:
            visited[j] = True
            # a found change: reported by the sensor (or read from the labels) AND of a kind
            # that counts (the labels say which kind it is)
            if reported and data.counted[j] and not changed[j]:
                changed[j] = True
                to_change.append(total)
        node = target + 1
        if len(to_change) >= n:
            success = True
            break
        if ended:
            break
    return EpisodeResult(
        pair=job.index,
        scene_id=job.scene_id,
        prior_id=job.prior_id,
        realised_id=job.realised_id,
        n=n,
        planner=planner_name,
        success=success,
        distance=total,
        distance_to_change=to_change,
        steps=steps,
        false_detections=false,
        sim_steps=sim_steps,
        wall_s=time.perf_counter() - t0,
        trajectory=traj,
    )


def _trajectory_points(
    env: Any, metric: str, start_xy: FloatArray, data: PairData
) -> list[tuple[float, float, float]]:
    """(x, y, yaw 0) of the start and of every object's inspection point, for episodes that
    do not drive: the viewpoints (``euclidean``) or the prior centroids."""
    if metric == "euclidean":
        xy = env.viewpoints()
    else:
        prior = env.prior_scan.objects
        xy = prior.centroids[np.searchsorted(prior.instance_ids, env.object_ids), :2]
    pts = np.vstack([start_xy[None, :2], xy])
    return [(float(x), float(y), 0.0) for x, y in pts]


class _EnvInspector:
    """Drives the MuJoCo base to an object's viewpoint and reports what the sensor said."""

    def __init__(self, env: Any, data: PairData) -> None:
        self.env = env
        self.data = data
        self.trajectory: tuple[tuple[float, float, float], ...] = ()
        self.sim_steps = 0
        self.false_detections = 0

    def step(self, target: int) -> tuple[float, list[tuple[int, bool]], bool]:
        """(metres driven, [(object, sensor reported a change)], the env episode ended)."""
        _, _, terminated, truncated, info = self.env.step(target)
        self.trajectory = tuple(info["trajectory"])
        self.sim_steps = int(info["total_sim_steps"])
        self.false_detections = int(info["false_detections"])
        readings = info.get("sensed") or ((target, info["reading"]),)
        sensed = [(int(j), bool(r.changed)) for j, r in readings]
        return float(info["distance"]), sensed, bool(terminated or truncated)
