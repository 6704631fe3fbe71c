"""The benchmark's episodes: every planner on every (pair, n) trial of a job, in the robot.

:class:`WorkerContext` is everything one process needs and builds once (the env, the DeltaVSG
predictor, the generator's ground truth, the class rates); :func:`run_pair` runs every
(n, planner) episode of one :class:`~vsg_sim.benchmark.config.PairJob` in it and returns plain
:class:`~vsg_sim.benchmark.config.EpisodeResult` records. Each episode is the one loop,
:func:`vsg_sim.planners.episode.run_episode`: the protocol decides the inspector (the env
driving and sensing, or the map's geometry), what a leg is charged, and which changes count;
the planner's needs are met by :meth:`WorkerContext.supply`. Nothing here knows how jobs are
distributed (:mod:`vsg_sim.runtime.executor`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.benchmark.config import (
    BenchmarkConfig,
    BenchmarkError,
    EpisodeResult,
    PairJob,
    episode_from_journal,
    model_free,
)
from vsg_sim.benchmark.protocol import (
    UNREACHABLE_COST,
    counted_changes,
    counted_probabilities,
    straight_line_matrix,
    target_centroid_matrix,
)
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import Dataset
from vsg_sim.envs.inspection import EnvInspector, planning_problem
from vsg_sim.planners import MatrixInspector, Need, prepare_planner, run_episode
from vsg_sim.planners.episode import EpisodeTrace, Inspector
from vsg_sim.planners.tsp import TspConfig

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

__all__ = [
    "Loaded",
    "PairData",
    "WorkerContext",
    "WorkerSpec",
    "episode_seed",
    "load_inputs",
    "open_context",
    "run_pair",
    "run_trial_episode",
    "support_indices",
    "trial_episode",
]


#: Futures per pair drawn for the planners that read the generator's joint change law, and
#: their seed (``sample_outcomes``; the training futures use the same process, another seed
#: would give other draws of the same law).
FUTURES = 128
FUTURES_SEED = 1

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


@dataclass(frozen=True)
class Loaded:
    """What a process loads once per run: the data set, the generator's truth, the model.

    Attributes:
        dataset: the data set (the whole set in the run's own process; a worker loads only
            the split of the trials).
        truth: the generator's :class:`~vsg_sim.synth.GeneratorTruth` (synthetic data), or
            ``None`` (real data).
        predictor: the DeltaVSG :class:`~vsg_sim.learning.prediction.Predictor`, or ``None``
            when no planner of the run needs a model.
    """

    dataset: Dataset
    truth: Any
    predictor: Any

    @property
    def scan_transforms(self) -> dict[str, FloatArray]:
        """Rescan -> reference transforms of the generator (short-form rescans have none in
        ``3RScan.json``); empty for real data."""
        return {t.rescan_id: t.transform for t in self.truth} if self.truth is not None else {}


def load_inputs(
    root: str, config: BenchmarkConfig, splits: tuple[str, ...] | None = None
) -> Loaded:
    """Load the data set (``splits`` only, default all), the truth and the model once."""
    from vsg_sim.data.reader import load_dataset
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT, Predictor
    from vsg_sim.synth import GROUND_TRUTH_FILE, load_ground_truth

    predictor = None
    if config.needs(Need.MODEL_PROBABILITIES):
        checkpoint = config.checkpoint or DEFAULT_CHECKPOINT
        try:
            predictor = Predictor.from_checkpoint(checkpoint)
        except Exception as exc:
            raise BenchmarkError(f"cannot use checkpoint {checkpoint}: {exc}") from None
    dataset = (
        load_dataset(Path(root)) if splits is None else load_dataset(Path(root), splits=splits)
    )
    # the generator's true probabilities, on synthetic data only (a broken sidecar raises)
    truth = load_ground_truth(root) if (Path(root) / GROUND_TRUTH_FILE).exists() else None
    return Loaded(dataset, truth, predictor)


@dataclass(frozen=True)
class WorkerSpec:
    """What a worker builds its context from (picklable: sent to every worker process).

    Attributes:
        config: the run's options.
        root: the data set root (resolved).
        class_rates: (C, 3) per-class change rates of the training split.
        activity_weights: (K,) the adaptive planner's activity prior, or ``None``.
        sight_detection: the ``adaptive_sighted`` planner's detection per line-of-sight bin
            (:func:`vsg_sim.benchmark.priors.training_sight_detection`), or ``None``.
        loaded: the run's own loaded inputs, reused by a context built in the same process;
            never pickled (a worker process loads its own).
    """

    config: BenchmarkConfig
    root: str
    class_rates: np.ndarray
    activity_weights: np.ndarray | None = None
    sight_detection: dict[str, Any] | None = None
    loaded: Loaded | None = field(default=None, compare=False, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["loaded"] = None  # the data set and the model stay in this process
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)


def env_options(config: BenchmarkConfig, loaded: Loaded) -> dict[str, Any]:
    """The benchmark env's options besides its split and noise: objects, sensing, frames."""
    return {
        "max_objects": 256,
        "sensing": "viewpoint" if config.protocol.sensing == "viewpoint" else "object",
        "scan_transforms": loaded.scan_transforms,
    }


class WorkerContext:
    """Everything one process needs for the run's episodes: the env, the model, the truth.

    Args:
        spec: the run's spec; its ``loaded`` inputs are used when present, else the split
            of the trials, the truth and the model are loaded here.
    """

    def __init__(self, spec: WorkerSpec) -> None:
        from vsg_sim.envs.change_detection import VSGChangeDetectionEnv

        config = spec.config
        loaded = spec.loaded or load_inputs(spec.root, config, splits=(config.split,))
        self.config = config
        self.protocol = config.protocol
        self.env = VSGChangeDetectionEnv(
            loaded.dataset,
            split=config.split,
            cache_size=0,
            **env_options(config, loaded),
            **config.env_noise(),  # none at the default rates: the env before issue 24
        )
        self.dataset = loaded.dataset
        self.predictor = loaded.predictor
        self.truth = loaded.truth
        self.class_rates = counted_probabilities(spec.class_rates, config.protocol)
        self.activity_weights = spec.activity_weights
        self.sight_detection = spec.sight_detection
        self._transforms = loaded.scan_transforms
        self._predicted: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._pairs: dict[int, PairData] = {}
        self._root = spec.root
        self._futures: Any = None  # the split's sampled futures, drawn on first use
        self._reused: dict[tuple[str, str, int, str], EpisodeResult] | None = None

    def predicted(self, scan_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(ids, (N, 3) probabilities) of DeltaVSG on a prior scan (cached)."""
        if scan_id not in self._predicted:
            if self.predictor is None:
                raise RuntimeError("no model loaded")
            scan = self.dataset.scene_of_scan(scan_id).scan(scan_id)
            vsg = self.predictor.predict(scan)
            self._predicted[scan_id] = (vsg.instance_ids, vsg.probabilities)
        return self._predicted[scan_id]

    def reused_episodes(self) -> dict[tuple[str, str, int, str], EpisodeResult]:
        """``(prior, realised, n, planner) -> episode`` of the model-free planners this run
        plays, from the journal of ``config.reuse_episodes`` (read once; empty without)."""
        folder = self.config.reuse_episodes
        if folder is None:
            return {}
        if self._reused is None:
            from vsg_sim.runtime.journal import read_journal
            from vsg_sim.runtime.run_folder import journal_name

            wanted = {p for p in self.config.planners if model_free(p)}
            state = read_journal(Path(folder) / journal_name("benchmark"), "benchmark")
            self._reused = {
                (e.prior_id, e.realised_id, e.n, e.planner): e
                for record in state.records.values()
                for e in map(episode_from_journal, record.result)
                if e.planner in wanted
            }
        return self._reused

    def pair_data(self, job: PairJob) -> PairData:
        """What the protocol needs of the pair (after ``env.reset`` on it; cached)."""
        if job.index not in self._pairs:
            self._pairs[job.index] = _pair_data(self, job)
        return self._pairs[job.index]

    def forget_pairs(self) -> None:
        """Drop the cached pair data (a long run that visits each pair once)."""
        self._pairs.clear()

    def true_probabilities(self, job: PairJob, ids: np.ndarray) -> np.ndarray | None:
        """(N, 3) the generator's true probabilities of the pair's objects ``ids`` (``None``
        on real data)."""
        if self.truth is None:
            return None
        t = self.truth.pair(job.prior_id, job.realised_id)
        return np.asarray(t.probabilities)[np.searchsorted(t.instance_ids, ids)]

    def true_futures(self, job: PairJob, ids: np.ndarray) -> np.ndarray | None:
        """(K, N) bool: K outcomes of the pair drawn from the generator's change process
        (:func:`vsg_sim.synth.sample_outcomes`, cascades included), which of the objects
        ``ids`` changed in a way that counts (``None`` on real data). Detectability is not
        modelled in a future (as in the true probabilities)."""
        if self.truth is None:
            return None
        if self._futures is None:  # one draw per worker for the split's scenes
            from vsg_sim.synth import read_config, sample_outcomes

            scenes = [s.scene_id for s in self.dataset.split(self.config.split)]
            config = read_config(self._root)
            self._futures = sample_outcomes(config, FUTURES, FUTURES_SEED, scenes=scenes)
        f = self._futures.pair(job.prior_id, job.realised_id)
        y, mask = f.labels()
        counted = np.any(y & mask & self.protocol.columns[None, None, :], axis=2)  # (K, N_all)
        return np.asarray(counted[:, np.searchsorted(f.instance_ids, ids)])

    def supply(self, job: PairJob, data: PairData, beliefs: FloatArray | None = None) -> Any:
        """What meets each planner need on ``job`` (the env reset on it), in its counted form.

        ``beliefs``: (N, 3) probabilities of the env's objects that stand in for DeltaVSG's
        prediction (a long-term belief, :mod:`vsg_sim.benchmark.long_term`)."""
        ids = self.env.object_ids
        protocol = self.protocol

        def get(need: Need) -> Any:
            if need is Need.MODEL_PROBABILITIES:
                if beliefs is not None:
                    return counted_probabilities(beliefs, protocol)
                pid, p = self.predicted(job.prior_id)
                return counted_probabilities(p[np.searchsorted(pid, ids)], protocol)
            if need is Need.TRUE_PROBABILITIES:
                true = self.true_probabilities(job, ids)
                return None if true is None else counted_probabilities(true, protocol)
            if need is Need.TRUE_FUTURES:
                return self.true_futures(job, ids)
            if need is Need.REALISED_CHANGES:  # what any planner could find
                if protocol.sensing == "label":
                    return data.counted.copy()
                return data.counted & self.env.detectable_changes()
            return {
                Need.CLASS_RATES: self.class_rates,
                Need.ACTIVITY_PRIOR: self.activity_weights,
                Need.SIGHT_DETECTION: self.sight_detection,
                Need.POLICY: self.config.policy,
            }[need]

        return get


def open_context(spec: WorkerSpec) -> WorkerContext:
    """The executor's set-up of a worker: one torch thread (many tiny graphs, several workers
    on few cores: threads only contend), then the context."""
    import torch

    torch.set_num_threads(1)
    return WorkerContext(spec)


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
    """Every (n, planner) episode of one pair, in the order n, then the config's planners.

    Trajectories are kept only for the pairs the recording shows (``job.record``); with
    ``config.reuse_episodes`` the model-free planners' episodes of pairs not recorded are
    read from that run."""
    out = []
    reused = context.reused_episodes() if not job.record else {}
    for n in job.n_values:
        seed = episode_seed(context.config, job, n)
        for planner in context.config.planners:
            key = (job.prior_id, job.realised_id, n, planner)
            result = (
                reused[key] if key in reused else run_trial_episode(context, job, n, planner, seed)
            )
            if not job.record:
                result.trajectory = []
                result.believed_trajectory = []
            out.append(result)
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


def run_trial_episode(
    context: WorkerContext, job: PairJob, n: int, planner_name: str, seed: int
) -> EpisodeResult:
    """One planner on trial (pair, n), from the start pose drawn by ``seed``."""
    return trial_episode(context, job, n, planner_name, seed)[0]


def trial_episode(
    context: WorkerContext,
    job: PairJob,
    n: int,
    planner_name: str,
    seed: int,
    beliefs: Callable[[NDArray[np.int64]], FloatArray] | None = None,
) -> tuple[EpisodeResult, EpisodeTrace]:
    """:func:`run_trial_episode` with its trace; ``beliefs(env object ids) -> (N, 3)`` stands
    in for DeltaVSG's prediction (:meth:`WorkerContext.supply`)."""
    t0 = time.perf_counter()
    env = context.env
    protocol = context.protocol
    # the env counts every change; the episode ends when n changes THAT COUNT were found
    env.reset(
        seed=seed,
        options={"scene_id": job.scene_id, "pair": (job.prior_id, job.realised_id), "n": None},
    )
    data = context.pair_data(job)
    start_xy = np.asarray(env.robot_pose[:2], dtype=np.float64)
    plan, charge = planning_matrices(context, data, start_xy)
    base = planning_problem(env, plan, n, seed, supports=data.supports)
    # reproducible tours: the same seed gives the same numbers on any machine
    planner, problem, realised = prepare_planner(
        planner_name,
        base,
        context.supply(job, data, None if beliefs is None else beliefs(env.object_ids)),
        tsp_config=TspConfig(deterministic=True, seed=seed),
    )
    inspector: Inspector
    if protocol.steps_env:
        inspector = env_inspector = EnvInspector(env, reveal_labels=protocol.sensing == "label")
    else:  # nothing drives: the labels say what changed, the protocol's geometry what it cost
        points = _trajectory_points(env, protocol.metric, start_xy, data)
        inspector = MatrixInspector(plan, np.ones(len(env.object_ids), dtype=bool), points)
        env_inspector = None
    trace = run_episode(
        planner, problem, inspector, realised=realised, counts=data.counted, charge=charge
    )
    result = EpisodeResult(
        pair=job.index,
        scene_id=job.scene_id,
        prior_id=job.prior_id,
        realised_id=job.realised_id,
        n=n,
        planner=planner_name,
        success=trace.success,
        distance=trace.distance,
        distance_to_change=trace.distance_to_change,
        steps=trace.steps,
        false_detections=env_inspector.false_detections if env_inspector else 0,
        sim_steps=env_inspector.sim_steps if env_inspector else 0,
        wall_s=time.perf_counter() - t0,
        trajectory=trace.trajectory,
        believed_trajectory=env_inspector.believed_trajectory if env_inspector else [],
        info=trace.info,
    )
    return result, trace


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
