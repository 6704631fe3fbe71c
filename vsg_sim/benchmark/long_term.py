"""``python -m vsg_sim.benchmark --visits T``: a robot that comes back, T visits to each place.

Every test-split place of a multi-visit data set (:mod:`vsg_sim.data.visits`; default: the
embedded synthetic set's multi-visit form, ``python -m vsg_sim.data generate --visits T``) is
visited ``T`` times; at visit ``t`` the robot's map is the scene it left at visit ``t - 1``,
and it must find ``n`` of the changes made since (fewer where fewer are detectable; none
detectable: no episode that visit). Each agent lives through the whole sequence on its own:

* ``coverage``: full coverage, the same every visit;
* ``static``: VSG-Planner (``--planners``: another planner that reads the model's
  probabilities) on DeltaVSG's prediction from the graph each object first appeared in (the
  reference for most): a VSG computed once;
* ``online``: the same planner on the online VSG (:mod:`vsg_sim.learning.online`): DeltaVSG on
  the latest graph, updated by what this agent's robot sensed at its earlier visits;
* ``history``: the same planner on the history-only frequency model, updated the same way;
* ``oracle``: the clairvoyant planner (reads the true changes; the floor).

All agents of one visit start from the same pose. Per visit the run reports each agent's mean
distance to ``n`` and the paired differences of VSG-Planner online - static, with percentile
intervals of a bootstrap over places (one sequence per place: the independent unit), and each
belief's prediction of the visit (expected pooled and within-class AUROC against the
generator's true probabilities, :mod:`vsg_sim.learning.expected`, with BCa intervals of the
paired differences over the same scenes). The beliefs' prior strengths are fitted on the
validation split's sequences (:func:`vsg_sim.learning.long_term.fit_strengths`), the history
model's pooled rate on the training split. Outputs in ``--out``: ``long_term.json``,
``long_term.md``, ``long_term.png`` (both figures against the visit index) and
``long_term.rrd`` (the recorded places, one recording episode per visit: the timeline steps
through the visits), journalled and resumable like the single-visit benchmark.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.benchmark.config import BenchmarkConfig, BenchmarkError, PairJob
from vsg_sim.benchmark.episodes import (
    Loaded,
    WorkerContext,
    WorkerSpec,
    episode_seed,
    load_inputs,
    trial_episode,
)
from vsg_sim.benchmark.long_term_report import (
    AGENTS,
    BELIEF_AGENTS,
    plot_long_term,
    summarise_long_term,
    write_long_term_recording,
)
from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from vsg_sim.data.visits import VisitSequence, read_visit_times, visit_sequences
from vsg_sim.envs.episodes import EpisodeError
from vsg_sim.learning.long_term import (
    VisitInput,
    beliefs_before,
    fit_strengths,
    pooled_rate,
    record_visit,
    visit_inputs,
)
from vsg_sim.learning.online import ObjectRecord, Strengths
from vsg_sim.runtime import (
    RunFolder,
    SignalGuard,
    TaskCodec,
    Work,
    fingerprint,
    make_executor,
    peak_rss_mb,
    run_journalled,
)
from vsg_sim.runtime.journal import file_digest
from vsg_sim.synth.config import DEFAULT_VISITS

FloatArray = NDArray[np.float64]

#: The planner of an agent without a belief (the belief agents use the run's planner).
FIXED_PLANNERS = {"coverage": "coverage", "oracle": "oracle"}
OUTPUT_FILES = ("long_term.json", "long_term.md", "long_term.png", "long_term.rrd")


@dataclass(frozen=True)
class LongTermConfig:
    """A long-term run.

    Attributes:
        visits: visits per place (the data set's places need at least that many rescans).
        n: changes to find at each visit (capped by the detectable ones).
        data: multi-visit data set root (``None``: the embedded set's multi-visit form with
            ``visits`` visits and ``data_seed``).
        data_seed: seed of that generated set.
        split: the split whose places are the trials (``validation`` fits the strengths).
        seed: start poses and bootstrap.
        max_scenes: only the first places of the split (``None``: all).
        workers: parallel processes.
        checkpoint: DeltaVSG checkpoint (``None``: the shipped model).
        planner: the registry planner of the belief agents (it must read only the model's
            probabilities; default ``vsg``, VSG-Planner).
        record_scenes: places written to the recording.
        bootstrap: replicates of every interval.
        draws: outcome draws of the expected AUROCs.
        out: output folder.
    """

    visits: int = DEFAULT_VISITS
    n: int = 3
    data: Path | None = None
    data_seed: int = 0
    split: str = "test"
    seed: int = 0
    max_scenes: int | None = None
    workers: int = 1
    checkpoint: Path | None = None
    planner: str = "vsg"
    record_scenes: int = 1
    bootstrap: int = 1000
    draws: int = 1000
    out: Path = Path("runs/long_term")

    def __post_init__(self) -> None:
        from vsg_sim.synth.config import MAX_VISITS

        if not isinstance(self.visits, int) or not 1 <= self.visits <= MAX_VISITS:
            raise BenchmarkError(f"--visits must be in 1..{MAX_VISITS}, got {self.visits!r}")
        if not isinstance(self.n, int) or self.n < 1:
            raise BenchmarkError(f"--n must be a positive integer, got {self.n!r}")
        if self.split not in ("validation", "test"):
            raise BenchmarkError(f"--split must be validation or test, got {self.split!r}")
        if self.max_scenes is not None and self.max_scenes < 2:
            raise BenchmarkError(f"--max-pairs must be >= 2 places, got {self.max_scenes!r}")
        from vsg_sim.planners import Need, planner_class

        try:
            needs = planner_class(self.planner).needs
        except Exception as exc:
            raise BenchmarkError(f"--planners: {exc}") from None
        if set(needs) != {Need.MODEL_PROBABILITIES}:
            raise BenchmarkError(
                f"--planners {self.planner!r}: the belief agents need a planner that reads only "
                "the model's probabilities (e.g. vsg, expected_distance, adaptive)"
            )
        for name in ("bootstrap", "draws"):
            if getattr(self, name) < 10:
                raise BenchmarkError(f"{name} must be >= 10, got {getattr(self, name)!r}")

    def benchmark_config(self) -> BenchmarkConfig:
        """The single-visit config whose machinery (env, model, protocol) each visit uses."""
        return BenchmarkConfig(
            data=self.data,
            split=self.split,  # type: ignore[arg-type]
            planners=tuple(dict.fromkeys([*FIXED_PLANNERS.values(), self.planner])),
            n_values=(self.n,),
            seed=self.seed,
            workers=self.workers,
            checkpoint=self.checkpoint,
            record_pairs=0,
            out=self.out,
        )


@dataclass(frozen=True)
class SequenceJob:
    """One place and its visits (one unit of work)."""

    index: int
    scene_id: str
    scan_ids: tuple[str, ...]
    days: tuple[float, ...] | None
    record: bool = False


@dataclass(frozen=True)
class LongTermSpec:
    """What a worker builds its context from (picklable)."""

    worker: WorkerSpec
    strengths: Strengths
    n: int
    split: str
    planner: str


@dataclass
class LongTermContext:
    """A worker's env, model and truth (:class:`WorkerContext`) and the beliefs' strengths."""

    base: WorkerContext
    spec: LongTermSpec


def open_long_term(spec: LongTermSpec) -> LongTermContext:
    """The executor's set-up of a worker (one torch thread, then the context)."""
    import torch

    torch.set_num_threads(1)
    return LongTermContext(WorkerContext(spec.worker), spec)


def _rounded(a: np.ndarray, digits: int = 6) -> list[Any]:
    return np.round(np.asarray(a, dtype=np.float64), digits).tolist()


def run_sequence(context: LongTermContext, job: SequenceJob) -> dict[str, Any]:
    """Every agent through every visit of one place; plain JSON-able records.

    Returns ``{"visits": [...], "episodes": [...]}``: per visit the rows of the prediction
    metrics (ids, classes, labels, true probabilities, each belief), per (visit, agent) the
    episode's figures.
    """
    base = context.base
    seq = VisitSequence(job.scene_id, context.spec.split, job.scan_ids, job.days)  # type: ignore[arg-type]
    inputs = visit_inputs(base.dataset, [seq], base.predicted, base.truth)[0]
    records = {agent: ObjectRecord() for agent in AGENTS}
    visits: list[dict[str, Any]] = []
    episodes: list[dict[str, Any]] = []
    for v in inputs:
        # each agent's beliefs before this visit, from what ITS robot sensed
        beliefs_of = {a: beliefs_before(v, records[a], context.spec.strengths) for a in AGENTS}
        visits.append(_visit_record(v, beliefs_of))
        for agent in AGENTS:
            episodes.append(_agent_visit(context, job, v, agent, beliefs_of[agent], records[agent]))
        base.forget_pairs()  # one visit's pair data at a time
    return {"visits": visits, "episodes": episodes}


def _visit_record(v: VisitInput, beliefs_of: dict[str, dict[str, FloatArray]]) -> dict[str, Any]:
    """The prediction rows of one visit: labels, truth and each belief agent's own belief."""
    return {
        "visit": v.visit,
        "day": v.day,
        "ids": v.ids.tolist(),
        "classes": v.classes.tolist(),
        "y": v.y.astype(int).tolist(),
        "mask": v.mask.astype(int).tolist(),
        "p_true": None if v.p_true is None else _rounded(v.p_true),
        "beliefs": {b: _rounded(beliefs_of[b][b]) for b in BELIEF_AGENTS},
    }


def _agent_visit(
    context: LongTermContext,
    job: SequenceJob,
    v: VisitInput,
    agent: str,
    beliefs: dict[str, FloatArray],
    record: ObjectRecord,
) -> dict[str, Any]:
    """One agent's episode at visit ``v`` (none where nothing can be found); what its robot
    sensed goes to ``record``."""
    base = context.base
    env = base.env
    n = context.spec.n
    pair = PairJob(job.index * 100 + v.visit, job.scene_id, v.prior_id, v.scan_id, (n,))
    seed = episode_seed(base.config, pair, n)  # every agent of the visit starts alike
    detectable, unusable = 0, None
    scene = base.dataset.scene(job.scene_id)
    if env.true_changes(scene, v.prior_id, v.scan_id)[1].any():  # else the env refuses it
        try:
            env.reset(
                seed=seed,
                options={"scene_id": job.scene_id, "pair": (v.prior_id, v.scan_id), "n": None},
            )
        except EpisodeError as exc:  # e.g. no free cell for the base in this visit
            unusable = str(exc)
        else:
            data = base.pair_data(pair)
            detectable = int((data.counted & env.detectable_changes()).sum())
    row: dict[str, Any] = {"visit": v.visit, "agent": agent, "n": min(n, detectable),
                           "detectable": detectable, "unusable": unusable}  # fmt: skip
    if row["n"] == 0:  # nothing to find (or no room for the base): no episode
        return {**row, "success": False, "distance": None, "sensed": 0}
    scores = beliefs[agent] if agent in BELIEF_AGENTS else None
    planner = FIXED_PLANNERS.get(agent, context.spec.planner)
    result, trace = trial_episode(
        base, pair, row["n"], planner, seed,
        beliefs=None if scores is None else _rows_of(v, scores),
    )  # fmt: skip
    sensed = np.searchsorted(v.ids, env.object_ids[np.asarray(trace.sensed, dtype=int)])
    record_visit(v, record, sensed.astype(np.int64))
    return {
        **row,
        "success": result.success,
        "distance": round(result.distance, 4),
        "steps": result.steps,
        "distance_to_change": [round(x, 4) for x in result.distance_to_change],
        "sensed": len(trace.sensed),
        "trajectory": [list(p) for p in result.trajectory] if job.record else [],
    }


def _rows_of(v: VisitInput, scores: FloatArray) -> Any:
    """``env object ids -> (N, 3)`` rows of ``scores`` (rows = ``v.ids``)."""

    def rows(ids: NDArray[np.int64]) -> FloatArray:
        return np.asarray(scores[np.searchsorted(v.ids, ids)])

    return rows


CODEC: TaskCodec[SequenceJob, dict[str, Any]] = TaskCodec(
    key=lambda job: str(job.index),
    task_to_json=lambda job: asdict(job),
    task_from_json=lambda d: SequenceJob(
        **{
            **d,
            "scan_ids": tuple(d["scan_ids"]),
            "days": None if d["days"] is None else tuple(d["days"]),
        }
    ),
    result_to_json=lambda job, result: result,
    result_from_json=lambda result: result,
)


def _inputs(config: LongTermConfig) -> tuple[str, Loaded, tuple[VisitSequence, ...]]:
    """Data root, loaded inputs and the sequences with at least ``visits`` visits."""
    from vsg_sim.data.fileio import check_writable_dir

    check_writable_dir(config.out)
    if config.data is None:
        from vsg_sim.synth import SynthConfig
        from vsg_sim.synth.cache import cached_dataset_root

        root = str(cached_dataset_root(SynthConfig(seed=config.data_seed, visits=config.visits)))
    else:
        root = str(config.data)
    loaded = load_inputs(root, config.benchmark_config())
    times = read_visit_times(root)
    sequences = visit_sequences(loaded.dataset, times, min_visits=config.visits)
    if not any(s.split == config.split for s in sequences):
        raise BenchmarkError(
            f"{root}: no {config.split!r} place has {config.visits} visits (rescans); write a "
            f"multi-visit set with `python -m vsg_sim.data generate --visits {config.visits}`"
        )
    trimmed = tuple(
        VisitSequence(s.scene_id, s.split, s.scan_ids[: config.visits + 1],
                      None if s.days is None else s.days[: config.visits + 1])
        for s in sequences
    )  # fmt: skip
    return root, loaded, trimmed


def fit_beliefs(loaded: Loaded, sequences: Sequence[VisitSequence]) -> Strengths:
    """The beliefs' prior strengths on the validation sequences (DeltaVSG's predictions of
    their scans, each once) and the history model's pooled rate on the training ones."""
    predictor = loaded.predictor
    if predictor is None:
        raise BenchmarkError("the long-term run needs the DeltaVSG checkpoint")
    cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def predict(scan_id: str) -> tuple[np.ndarray, np.ndarray]:
        if scan_id not in cache:
            vsg = predictor.predict(loaded.dataset.scene_of_scan(scan_id).scan(scan_id))
            cache[scan_id] = (vsg.instance_ids, vsg.probabilities)
        return cache[scan_id]

    by_split = {sp: [s for s in sequences if s.split == sp] for sp in ("train", "validation")}
    base_rate = pooled_rate(loaded.dataset, by_split["train"])
    validation = visit_inputs(loaded.dataset, by_split["validation"], predict, loaded.truth)
    return fit_strengths(validation, base_rate)


def run_long_term(
    config: LongTermConfig, progress: bool = True, resume: bool = False, restart: bool = False
) -> dict[str, Any]:
    """Run every place's visits, write the outputs as one set; returns the results document."""
    from vsg_sim.benchmark.priors import class_change_rates
    from vsg_sim.data.labels import LabelConfig
    from vsg_sim.data.taxonomy import default_taxonomy

    t0 = time.perf_counter()
    root, loaded, sequences = _inputs(config)
    strengths = fit_beliefs(loaded, sequences)
    trials = [s for s in sequences if s.split == config.split][: config.max_scenes]
    jobs = [
        SequenceJob(k, s.scene_id, s.scan_ids, s.days, record=k < config.record_scenes)
        for k, s in enumerate(trials)
    ]
    rates = class_change_rates(loaded.dataset, default_taxonomy().num_classes, LabelConfig())
    spec = LongTermSpec(WorkerSpec(config.benchmark_config(), root, rates, loaded=loaded),
                        strengths, config.n, config.split, config.planner)  # fmt: skip
    options = {k: v for k, v in asdict(config).items() if k not in ("out", "workers")}
    options["data"] = root
    options["data_index_sha256"] = file_digest(f"{root}/3RScan.json")
    config_hash, options = fingerprint(options)
    with SignalGuard() as guard, RunFolder(config.out, "long-term", OUTPUT_FILES) as folder:
        run = run_journalled(
            folder,
            work=Work(spec, open_long_term, run_sequence),
            plan=lambda: jobs,
            codec=CODEC,
            config_hash=config_hash,
            options=options,
            executor=make_executor(None, config.workers),
            guard=guard,
            resume=resume,
            restart=restart,
            progress=progress,
            unit="place",
        )
        results = [run.results[str(j.index)] for j in run.tasks]
        doc = summarise_long_term(results, [j.scene_id for j in run.tasks], config)
        doc.update(
            strengths=strengths.to_json(),
            config={**options, "out": str(config.out), "workers": config.workers},
            data=root,
            places=len(run.tasks),
            selected_on="validation",
            selection="the beliefs' prior strengths: maximum likelihood of the validation "
            "split's visits (full observation); the history model's pooled rate: the training "
            "split",
            wall_s=round(time.perf_counter() - t0, 1),
            peak_rss_mb=round(peak_rss_mb(with_children=True), 1),
        )
        _write_outputs(folder.new_staging(), doc, results, run.tasks, loaded.dataset)
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return doc


def _write_outputs(
    staging: Path, doc: dict[str, Any], results: list[dict[str, Any]],
    jobs: Sequence[SequenceJob], dataset: Any,
) -> None:  # fmt: skip
    """The run's files in the staging folder (committed as one set by the caller)."""
    atomic_write_json(staging / "long_term.json", doc)
    atomic_write_text(staging / "long_term.md", doc["markdown"])
    atomic_write_bytes(staging / "long_term.png", plot_long_term(doc))
    write_long_term_recording(staging / "long_term.rrd", results, jobs, dataset, doc["markdown"])


def visits_of(results: Sequence[dict[str, Any]]) -> list[int]:
    """The visit indices of a run's results."""
    return sorted({int(v["visit"]) for r in results for v in r["visits"]})
