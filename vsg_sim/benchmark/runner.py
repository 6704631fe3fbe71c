"""``run_benchmark``: planners compared in the simulated robot.

For every reference -> rescan pair of a split (default: the synthetic test split), every n in
``n_values`` (default 1 ... 10) that the pair supports (at least n changed objects the robot
can inspect, :mod:`~vsg_sim.benchmark.jobs`), and every planner, one episode of
``VSGChangeDetection-v0`` is run (:mod:`~vsg_sim.benchmark.episodes`): the planner picks
objects of the prior map, the MuJoCo base drives to each one's viewpoint, the change sensor
reports, until n changes are found. All planners of one (pair, n) trial start from the same
pose (the env is reset with the same seed), so their distances are paired. Jobs go through an
executor (:mod:`~vsg_sim.benchmark.executor`: local processes, or Ray).

The run is restartable: every finished pair is appended to a journal
(:mod:`~vsg_sim.benchmark.journal`) in ``config.out/.benchmark-run/`` before the next one is
counted; ``resume=True`` runs only the pairs missing from it, and the figures come from the
journalled records either way, so they equal an uninterrupted run's. SIGINT / SIGTERM stop
the workers and raise :class:`~vsg_sim.runtime.RunInterrupted` with what was kept. The outputs
appear as one set (:mod:`~vsg_sim.benchmark.run_folder`: staged, then renamed into place
under a ``manifest.json``), never mixed with an earlier run's.

Outputs in ``config.out`` (:mod:`~vsg_sim.benchmark.report`):
``results.json`` (config, every episode, the summary), ``episodes.csv``, ``summary.md`` (the
tables), ``distance_to_n.png`` (the distance to the n-th change per planner) and
``benchmark.rrd`` (a Rerun recording: scene boxes coloured by DeltaVSG's predicted variability,
the true changes, every planner's trajectory, distance-to-n curves; ``python -m
vsg_sim.review`` reads it back), with ``journal.jsonl`` and ``manifest.json``.

Probabilities: ``vsg`` uses the DeltaVSG checkpoint (``checkpoint``, default the shipped
model), ``class_prior`` per-class change rates counted on the training split,
``vsg_true_prob`` the generator's true probabilities and ``oracle`` the true changes (the two
planners that read ground truth, marked ``*`` in tables). Figures are defined in
:mod:`vsg_sim.benchmark.metrics`.
"""

from __future__ import annotations

import json
import resource
import time
import uuid
from dataclasses import replace
from typing import Any

from tqdm import tqdm

from vsg_sim.benchmark.config import (
    MODEL_PLANNERS,
    BenchmarkConfig,
    BenchmarkError,
    config_to_json,
    episode_to_json,
)
from vsg_sim.benchmark.executor import (
    Executor,
    ExecutorConfig,
    PairOutcome,
    WorkerSpec,
    make_executor,
)
from vsg_sim.benchmark.jobs import detectable_change_counter, plan_jobs
from vsg_sim.benchmark.journal import (
    JournalState,
    JournalWriter,
    PairRecord,
    check_same_run,
    config_fingerprint,
    new_header,
)
from vsg_sim.benchmark.priors import class_change_rates, training_activity_prior
from vsg_sim.benchmark.report import write_outputs
from vsg_sim.benchmark.run_folder import RunFolder
from vsg_sim.benchmark.summary import summarise
from vsg_sim.data.fileio import check_writable_dir
from vsg_sim.data.labels import LabelConfig
from vsg_sim.data.scene import Dataset
from vsg_sim.runtime import RunInterrupted, SignalGuard, summarise_workers


def _check_inputs(config: BenchmarkConfig) -> tuple[str, Dataset, Any]:
    """Everything that can fail fast, before any long work: data, model, output folder.

    Returns the data root, the data set and the DeltaVSG predictor (``None`` when no planner
    of the run uses the model)."""
    from vsg_sim.data.reader import load_dataset
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT, Predictor

    check_writable_dir(config.out)
    if config.data is None:
        from vsg_sim.synth import default_dataset_root

        root = str(default_dataset_root())
    else:
        root = str(config.data)
    predictor = None
    if MODEL_PLANNERS & set(config.planners):
        try:
            predictor = Predictor.from_checkpoint(config.checkpoint or DEFAULT_CHECKPOINT)
        except Exception as exc:
            raise BenchmarkError(
                f"cannot use checkpoint {config.checkpoint or DEFAULT_CHECKPOINT}: {exc}"
            ) from None
    dataset = load_dataset(root)
    if not dataset.split(config.split):
        raise BenchmarkError(f"{root}: the data set has no {config.split!r} split")
    return root, dataset, predictor


def run_benchmark(
    config: BenchmarkConfig,
    progress: bool = True,
    executor: Executor | ExecutorConfig | None = None,
    resume: bool = False,
    restart: bool = False,
) -> dict[str, Any]:
    """Run every episode, write every output as one set; returns the results document.

    Args:
        config: the run.
        progress: show a progress bar over pairs.
        executor: where jobs run: an :class:`~vsg_sim.benchmark.executor.Executor`, or an
            :class:`~vsg_sim.runtime.ExecutorConfig` (default: the local executor
            with ``config.workers`` processes).
        resume: continue the run journalled in ``config.out`` (interrupted or finished; its
            options must be the same): only the pairs missing from the journal run.
        restart: discard an interrupted run in ``config.out`` instead of refusing to start.

    Raises:
        RunInterrupted: SIGINT / SIGTERM; the workers were stopped and every finished pair is
            in the journal (``detail`` says how to continue).
    """
    if resume and restart:
        raise BenchmarkError("resume and restart exclude each other")
    with SignalGuard() as guard:
        try:
            return _run(config, progress, executor, resume, restart, guard)
        except RunInterrupted as exc:
            if not exc.detail:
                exc.detail = "before any pair finished; nothing was written"
            raise


def _run(
    config: BenchmarkConfig,
    progress: bool,
    executor: Executor | ExecutorConfig | None,
    resume: bool,
    restart: bool,
    guard: SignalGuard,
) -> dict[str, Any]:
    from vsg_sim.data.taxonomy import default_taxonomy

    t_start = time.perf_counter()
    phases: dict[str, float] = {}  # seconds of the serial steps and of the pairs
    root, dataset, predictor = _check_inputs(config)
    taxonomy = default_taxonomy()
    rates = class_change_rates(dataset, taxonomy.num_classes, LabelConfig())
    activity = (
        training_activity_prior(dataset, predictor, config.protocol, taxonomy)
        if "adaptive_activity" in config.planners
        else None
    )
    config_hash, options = config_fingerprint(config, root)
    with RunFolder(config.out) as folder:
        phases["inputs_s"] = time.perf_counter() - t_start
        if not isinstance(executor, ExecutorConfig) and executor is not None:
            ex: Any = executor
        else:  # before the journal: an executor that cannot be made leaves nothing behind
            spec = WorkerSpec(config, root, rates, activity)
            ex = make_executor(executor or ExecutorConfig("local", config.workers), spec)
        state, writer = _open_journal(
            folder, config, dataset, root, config_hash, options, resume, restart
        )
        jobs = state.jobs
        unsupported = [n for n in config.n_values if not any(n in j.n_values for j in jobs)]
        todo = [j for j in jobs if j.index not in state.records]
        recorded = {j.index for j in jobs[: config.record_pairs]}
        bar = tqdm(
            total=len(jobs),
            initial=len(jobs) - len(todo),
            desc="benchmark pairs",
            unit="pair",
            disable=not progress,
        )
        phases["plan_s"] = time.perf_counter() - t_start - phases["inputs_s"]
        t_pairs = time.perf_counter()
        stream = ex.map_jobs(todo)
        try:
            for outcome in stream:
                _journal_outcome(outcome, state, writer, guard, outcome.job.index in recorded)
                bar.update()
        except RunInterrupted as exc:
            exc.detail = (
                f"{len(state.records)} of {len(jobs)} pairs finished and are kept in "
                f"{state.path}; run the same command with --resume to continue"
            )
            raise
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()  # stops the workers if the loop ended early
            writer.close()
            bar.close()
        phases["pairs_s"] = time.perf_counter() - t_pairs
        results = [e for j in jobs for e in state.records[j.index].episodes]
        results.sort(key=lambda r: (r.pair, r.n, config.planners.index(r.planner)))
        summary = summarise(results, config)
        summary["wall_s"] = round(time.perf_counter() - t_start, 1)
        summary["peak_rss_mb"] = round(peak_rss_mb(), 1)
        summary["unsupported_n"] = unsupported
        workers = summarise_workers(r.worker for r in state.records.values())
        describe = getattr(ex, "describe", None)
        summary["run"] = {
            "executor": describe() if callable(describe) else {"kind": type(ex).__name__},
            "pairs": len(jobs),
            "pairs_resumed": len(jobs) - len(todo),
            "workers": workers,
            "worker_peak_rss_mb": max((w["peak_rss_mb"] for w in workers), default=0.0),
            "phases_s": {k: round(v, 2) for k, v in phases.items()},
        }
        doc = {
            "config": config_to_json(config, root),
            "summary": summary,
            "episodes": [episode_to_json(r) for r in results],
        }
        staging = folder.new_staging()
        write_outputs(doc, results, dataset, replace(config, out=staging), jobs, rates, predictor)
        with guard.critical():
            folder.commit(str(state.header["run_id"]), config_hash)
    return doc


def _open_journal(
    folder: RunFolder,
    config: BenchmarkConfig,
    dataset: Dataset,
    root: str,
    config_hash: str,
    options: dict[str, Any],
    resume: bool,
    restart: bool,
) -> tuple[JournalState, JournalWriter]:
    """The journal to continue (``resume``) or a new one with the planned jobs."""
    if resume:
        state = folder.unfinished() or folder.adopt_committed_journal()
        if state is None:
            raise BenchmarkError(
                f"{config.out}: nothing to resume (no journal of an earlier run); run without --resume"
            )
        check_same_run(state, config_hash, options)
        return state, JournalWriter(state.path, truncate_to=state.valid_bytes)
    old = folder.unfinished() if not restart and folder.live_journal.exists() else None
    if old is not None and old.records:  # a journal without a finished pair keeps nothing
        raise BenchmarkError(
            f"{config.out} holds an interrupted run ({len(old.records)} of {len(old.jobs)} pairs "
            "finished); --resume continues it, --restart discards it"
        )
    folder.discard_unfinished()
    jobs = plan_jobs(dataset, config, detectable_change_counter(root, config))
    if not jobs:
        raise BenchmarkError(
            f"no {config.split!r} pair has at least {min(config.n_values)} changes; lower --n"
        )
    if not any(n in j.n_values for j in jobs for n in config.n_values):
        raise BenchmarkError(f"no pair supports any of n = {list(config.n_values)}")
    header = new_header(config_hash, options, jobs, uuid.uuid4().hex)
    writer = JournalWriter.create(folder.live_journal, header)
    return JournalState(folder.live_journal, header), writer


def _journal_outcome(
    outcome: PairOutcome,
    state: JournalState,
    writer: JournalWriter,
    guard: SignalGuard,
    keep_trajectory: bool,
) -> None:
    """Append a finished pair to the journal and keep it as a resume would read it back."""
    episodes = (
        outcome.episodes
        if keep_trajectory
        else [replace(e, trajectory=[]) for e in outcome.episodes]
    )
    line = PairRecord(outcome.job.index, episodes, outcome.worker, outcome.wall_s).to_json()
    with guard.critical():
        writer.append(line)
        state.records[outcome.job.index] = PairRecord.from_json(json.loads(json.dumps(line)))


def peak_rss_mb() -> float:
    """Peak resident memory of this process plus its largest finished child, MB (Linux KiB)."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return (own + children) / 1024.0
