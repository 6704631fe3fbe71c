"""What a benchmark run is asked to do and what it produces, as plain data.

:class:`BenchmarkConfig` holds every option (the CLI flags take their defaults from it);
:class:`PairJob` is one unit of work (a reference -> rescan pair and the n values it supports);
:class:`EpisodeResult` is one planner on one (pair, n) trial. Jobs and results are plain,
picklable dataclasses so that any executor (local processes today, Ray or a journal later) can
move them around; :func:`episode_to_json` / :func:`episode_from_json` are their JSON form.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from vsg_sim.benchmark.protocol import PROTOCOLS, Protocol
from vsg_sim.data.scene import SPLITS, Split
from vsg_sim.planners import UnknownPlannerError, planner_class
from vsg_sim.planners.needs import Need

DEFAULT_PLANNERS = (
    "coverage",
    "vsg",
    "class_prior",
    "expected_distance",
    "adaptive",
    "vsg_true_prob",
    "expected_distance_true_prob",
    "oracle",
)
#: The project's own planner, compared with VSG-Planner in the summary.
OWN_PLANNER = "adaptive"
#: The ceiling of planners that do not know the changes: where its DP is exact, the summary
#: gives every planner's share of the saving it achieves (the achievable saving).
CEILING_PLANNER = "bayes_optimal_true_prob"
#: Its counterpart for the generator's joint change law (cascades): its expected optimum per
#: trial is a second denominator of the achievable saving.
JOINT_CEILING_PLANNER = "bayes_optimal_joint_true"
QUICK_PAIRS = 8
#: The noise fields (issue 24): left out of the journal fingerprint while 0, so that runs
#: journalled before them resume.
ODOMETRY_FIELDS = ("odometry_translation_noise", "odometry_rotation_noise")
SENSOR_FIELDS = ("false_positive_rate", "false_negative_rate")
NOISE_FIELDS = ODOMETRY_FIELDS + SENSOR_FIELDS
QUICK_N = (1, 2, 3)


class BenchmarkError(ValueError):
    """The benchmark cannot run as asked (bad planner, n, data, checkpoint or output folder)."""


#: What a planner may read and still play the same episode whatever the model: the truth,
#: the training split's class rates and sight detection. Its episodes can be reused between
#: runs that differ only in the checkpoint (``BenchmarkConfig.reuse_episodes``).
MODEL_FREE_NEEDS = frozenset(
    {
        Need.TRUE_PROBABILITIES,
        Need.TRUE_FUTURES,
        Need.REALISED_CHANGES,
        Need.CLASS_RATES,
        Need.SIGHT_DETECTION,
    }
)


def model_free(planner: str) -> bool:
    """The planner's episodes do not depend on the DeltaVSG checkpoint or a policy."""
    return planner_class(planner).needs <= MODEL_FREE_NEEDS


@dataclass(frozen=True)
class BenchmarkConfig:
    """Every option of the benchmark (the CLI flags take their defaults from these fields).

    What each planner reads is declared on its class (:mod:`vsg_sim.planners.needs`); the run
    loads the model only when a planner needs one.

    Attributes:
        data: 3RScan-format data set root (``None``: the embedded synthetic data set).
        split: the split whose reference -> rescan pairs are the trials.
        planners: registry names (``vsg_sim.planners.available_planners()``).
        n_values: numbers of changes to find.
        seed: the one seed: start poses, planners' generators, bootstrap.
        workers: parallel processes (each holds its own env and model).
        checkpoint: DeltaVSG checkpoint (``None``: the shipped model).
        policy: the learned policy of planners that need one (``ppo``; ``None``: shipped).
        max_pairs: use only the first pairs of a seeded shuffle (``None``: all).
        record_pairs: pairs written to the Rerun recording.
        out: output folder.
        protocol: which changes count, how tours are planned and charged, what is sensed
            (:class:`~vsg_sim.benchmark.protocol.Protocol`; presets in ``PROTOCOLS``).
        odometry_translation_noise, odometry_rotation_noise: the base's odometry drift, m and
            rad per metre driven (``EnvConfig.odometry``, :mod:`vsg_sim.envs.odometry`;
            default 0: none). The base plans and steers by its believed pose, the sensor
            senses from the true one; the recording shows both paths.
        false_positive_rate, false_negative_rate: the change sensor's error rates
            (``SensorConfig``; default 0: a noise-free sensor).
        reuse_episodes: the output folder of a finished run with the same data, split,
            seed, n values, protocol and noise: the episodes of the planners that read no
            model (:data:`MODEL_FREE_NEEDS`) are taken from its journal instead of run again
            (each is the same episode: the same trial, start pose and seed; pairs the
            recording shows are run); the replication over training seeds passes its first
            run's (``None``: run everything).

    Every noise rate at 0 (the default) is the run before issue 24: the same episodes and
    figures, the same journal fingerprint.
    """

    data: Path | None = None
    split: Split = "test"
    planners: tuple[str, ...] = DEFAULT_PLANNERS
    n_values: tuple[int, ...] = tuple(range(1, 11))
    seed: int = 0
    workers: int = 1
    checkpoint: Path | None = None
    policy: Path | None = None
    max_pairs: int | None = None
    record_pairs: int = 8
    out: Path = Path("runs/benchmark")
    protocol: Protocol = PROTOCOLS["default"]
    odometry_translation_noise: float = 0.0
    odometry_rotation_noise: float = 0.0
    false_positive_rate: float = 0.0
    false_negative_rate: float = 0.0
    reuse_episodes: Path | None = None

    def __post_init__(self) -> None:
        if not self.planners:
            raise BenchmarkError("give at least one planner")
        for p in self.planners:
            try:
                planner_class(p)
            except UnknownPlannerError as exc:
                raise BenchmarkError(str(exc)) from None
        if len(set(self.planners)) != len(self.planners):
            raise BenchmarkError(f"planners listed twice: {list(self.planners)}")
        if not self.n_values or any(not isinstance(n, int) or n < 1 for n in self.n_values):
            raise BenchmarkError(f"n values must be integers >= 1, got {list(self.n_values)}")
        if self.split not in SPLITS:
            raise BenchmarkError(f"split must be one of {SPLITS}, got {self.split!r}")
        if self.workers < 1:
            raise BenchmarkError(f"workers must be >= 1, got {self.workers}")
        if self.max_pairs is not None and self.max_pairs < 1:
            raise BenchmarkError(f"max_pairs must be >= 1, got {self.max_pairs}")
        if not isinstance(self.protocol, Protocol):
            raise BenchmarkError(f"protocol must be a Protocol, got {type(self.protocol).__name__}")
        if self.record_pairs < 0:
            raise BenchmarkError(f"record_pairs must be >= 0, got {self.record_pairs}")
        object.__setattr__(self, "n_values", tuple(sorted(set(self.n_values))))
        self._check_noise()

    def _check_noise(self) -> None:
        """The noise rates are valid, and act under the protocol (clear errors if not)."""
        for name in ODOMETRY_FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not (
                isinstance(v, int | float) and math.isfinite(v) and v >= 0
            ):
                raise BenchmarkError(f"{name} must be a finite number >= 0, got {v!r}")
        for name in SENSOR_FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, int | float) and 0 <= v <= 1):
                raise BenchmarkError(f"{name} must be a number in [0, 1], got {v!r}")
        if self.protocol.sensing == "label" and any(getattr(self, n) for n in SENSOR_FIELDS):
            raise BenchmarkError(
                "false_positive_rate / false_negative_rate need a sensor: the protocol's "
                "sensing 'label' reveals the labels (use sensing 'object' or 'viewpoint')"
            )
        if not self.protocol.steps_env and any(getattr(self, n) for n in ODOMETRY_FIELDS):
            raise BenchmarkError(
                "odometry noise needs a base that drives: this protocol plans and senses on "
                "the map alone (use metric 'driven' or a sensing other than 'label')"
            )

    def env_noise(self) -> dict[str, Any]:
        """The env options of the noise rates: ``{}`` when every rate is 0 (the default env)."""
        from vsg_sim.envs.odometry import OdometryConfig

        out: dict[str, Any] = {}
        if any(getattr(self, n) for n in ODOMETRY_FIELDS):
            out["odometry"] = OdometryConfig(
                self.odometry_translation_noise, self.odometry_rotation_noise
            )
        if any(getattr(self, n) for n in SENSOR_FIELDS):
            from vsg_sim.envs.sensing import SensorConfig

            out["sensor"] = SensorConfig(
                false_positive_rate=self.false_positive_rate,
                false_negative_rate=self.false_negative_rate,
            )
        return out

    def needs(self, need: Need) -> bool:
        """Some planner of the run declares ``need``."""
        return any(need in planner_class(p).needs for p in self.planners)


@dataclass(frozen=True)
class PairJob:
    """One reference -> rescan pair and the n values it supports (one unit of work).

    ``record``: the recording shows the pair, so its episodes keep their trajectories."""

    index: int
    scene_id: str
    prior_id: str
    realised_id: str
    n_values: tuple[int, ...]
    record: bool = False
    #: changes of the kinds the protocol counts, and those of them the noiseless sensor can
    #: see from some viewpoint (the trials' n is capped by the latter); -1: not measured
    counted_changes: int = -1
    detectable_changes: int = -1


@dataclass
class EpisodeResult:
    """One planner on one (pair, n) trial."""

    pair: int
    scene_id: str
    prior_id: str
    realised_id: str
    n: int
    planner: str
    success: bool
    distance: float  # metres driven when the n-th change was found (or in all, on failure)
    distance_to_change: list[float]  # metres when the 1st, 2nd ... change was found
    steps: int
    false_detections: int
    sim_steps: int
    wall_s: float
    trajectory: list[tuple[float, float, float]] = field(default_factory=list, repr=False)
    #: under odometry drift: the poses the base believed it went through (recorded pairs
    #: only; empty otherwise); ``trajectory`` is the true path.
    believed_trajectory: list[tuple[float, float, float]] = field(default_factory=list, repr=False)
    #: what the planner reported of its episode (``Planner.episode_info``), e.g. whether the
    #: Bayes-optimal DP was exact; empty for most planners (and then not written).
    info: dict[str, Any] = field(default_factory=dict)


def config_to_json(config: BenchmarkConfig, root: str) -> dict[str, Any]:
    """The config as written to ``results.json`` (the data root resolved)."""
    d = asdict(config)
    if config.reuse_episodes is None:
        d.pop("reuse_episodes")  # results.json as before reuse existed
    else:
        d["reuse_episodes"] = str(config.reuse_episodes)
    d["data"] = root
    d["out"] = str(config.out)
    d["checkpoint"] = str(config.checkpoint) if config.checkpoint else "shipped default"
    d["policy"] = str(config.policy) if config.policy else "shipped default"
    d["protocol"]["changes"] = list(config.protocol.changes)
    d["protocol"]["preset"] = protocol_preset(config.protocol)
    return d


def protocol_preset(protocol: Protocol) -> str:
    """The name of the preset ``protocol`` equals, or ``"custom"``."""
    return next((k for k, v in PROTOCOLS.items() if v == protocol), "custom")


def episode_to_json(r: EpisodeResult) -> dict[str, Any]:
    """An episode as written to ``results.json`` (no trajectory, rounded)."""
    d = asdict(r)
    d.pop("trajectory")
    d.pop("believed_trajectory")
    if not d["info"]:
        d.pop("info")  # most planners report nothing: results.json stays as before
    d["distance"] = round(d["distance"], 4)
    d["distance_to_change"] = [round(x, 4) for x in d["distance_to_change"]]
    d["wall_s"] = round(d["wall_s"], 4)
    return d


def episode_from_journal(e: dict[str, Any]) -> EpisodeResult:
    """An episode as the run's journal holds it (every field, full precision)."""
    return EpisodeResult(
        **{
            **e,
            "distance_to_change": [float(x) for x in e["distance_to_change"]],
            "trajectory": [tuple(p) for p in e.get("trajectory", [])],
            "believed_trajectory": [tuple(p) for p in e.get("believed_trajectory", [])],
        }
    )


def episode_from_json(d: dict[str, Any]) -> EpisodeResult:
    """The inverse of :func:`episode_to_json` (the trajectory comes back empty)."""
    return EpisodeResult(**{**d, "distance_to_change": list(d["distance_to_change"])})
