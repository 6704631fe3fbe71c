"""``run_benchmark``: planners compared in the simulated robot.

For every reference -> rescan pair of a split (default: the synthetic test split), every n in
``n_values`` (default 1 ... 10) that the pair supports (at least n changed objects the robot
can inspect, :mod:`~vsg_sim.benchmark.jobs`), and every planner, one episode of
``VSGChangeDetection-v0`` is run (:mod:`~vsg_sim.benchmark.episodes`): the planner picks
objects of the prior map, the MuJoCo base drives to each one's viewpoint, the change sensor
reports, until n changes are found. All planners of one (pair, n) trial start from the same
pose (the env is reset with the same seed), so their distances are paired. The data set, the
generator's truth and the model are loaded once (worker processes load their own split).

The run is the runtime's (:mod:`vsg_sim.runtime`): one task per pair through an executor
(local processes, or Ray), every finished pair appended to the journal in
``config.out/.benchmark-run/`` before the next one is counted; ``resume=True`` runs only the
pairs missing from it, and the figures come from the journalled records either way, so they
equal an uninterrupted run's. SIGINT / SIGTERM stop the workers and raise
:class:`~vsg_sim.runtime.RunInterrupted` with what was kept. The outputs appear as one set
(:mod:`~vsg_sim.runtime.run_folder`: staged, then renamed into place under a
``manifest.json``), never mixed with an earlier run's.

Outputs in ``config.out`` (:mod:`~vsg_sim.benchmark.report`):
``results.json`` (config, every episode, the summary), ``episodes.csv``, ``summary.md`` (the
tables), ``distance_to_n.png`` (the distance to the n-th change per planner) and
``benchmark.rrd`` (a Rerun recording: scene boxes coloured by DeltaVSG's predicted variability,
the true changes, every planner's trajectory, distance-to-n curves; ``python -m
vsg_sim.review`` reads it back), with ``journal.jsonl`` and ``manifest.json``.

What each planner reads is declared on its class (:mod:`vsg_sim.planners.needs`): the
DeltaVSG checkpoint's predictions (``checkpoint``, default the shipped model), per-class
change rates counted on the training split, the generator's true probabilities or the true
changes (planners that read ground truth are marked ``*`` in tables), a learned policy
(``policy``). Figures are defined in :mod:`vsg_sim.benchmark.metrics`.

``results.json`` records ``split`` and ``selected_on``: ``"none"``, the run chooses nothing
(the planners and their constants are fixed in code); ``model_selection`` is the checkpoint's
own record (its epoch, calibration and thresholds on validation, and where its training
setting was chosen; :func:`vsg_sim.learning.selection.checkpoint_record`).
:mod:`~vsg_sim.benchmark.replication` repeats the run over data seeds.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from vsg_sim.benchmark.config import (
    NOISE_FIELDS,
    BenchmarkConfig,
    BenchmarkError,
    EpisodeResult,
    PairJob,
    config_to_json,
    episode_from_journal,
    episode_to_json,
)
from vsg_sim.benchmark.episodes import (
    Loaded,
    WorkerSpec,
    env_options,
    load_inputs,
    open_context,
    run_pair,
)
from vsg_sim.benchmark.jobs import detectable_change_counter, plan_jobs
from vsg_sim.benchmark.priors import (
    class_change_rates,
    training_activity_prior,
    training_sight_detection,
)
from vsg_sim.benchmark.report import OUTPUT_FILES, write_outputs
from vsg_sim.benchmark.summary import detectability, summarise
from vsg_sim.data.fileio import check_writable_dir
from vsg_sim.data.labels import LabelConfig
from vsg_sim.planners import Need, planner_class
from vsg_sim.runtime import (
    Executor,
    ExecutorConfig,
    JournalledRun,
    RunFolder,
    RunInterrupted,
    SignalGuard,
    TaskCodec,
    Work,
    fingerprint,
    make_executor,
    peak_rss_mb,
    run_journalled,
    summarise_workers,
)
from vsg_sim.runtime.journal import file_digest

#: The journal form of the benchmark's tasks (pairs) and results (their episodes).
PAIR_CODEC: TaskCodec[PairJob, list[EpisodeResult]] = TaskCodec(
    key=lambda job: str(job.index),
    task_to_json=lambda job: asdict(job),
    task_from_json=lambda d: PairJob(**{**d, "n_values": tuple(d["n_values"])}),
    result_to_json=lambda job, episodes: [asdict(e) for e in episodes],
    result_from_json=lambda rows: [episode_from_journal(e) for e in rows],
)
#: Options that do not change any figure (where and how fast the run goes).
#: Options that do not change a run's figures (episodes reused are the episodes run).
NEUTRAL_OPTIONS = frozenset({"out", "workers", "reuse_episodes"})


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
        executor: where pairs run: an :class:`~vsg_sim.runtime.Executor`, or an
            :class:`~vsg_sim.runtime.ExecutorConfig` (default: the local executor with
            ``config.workers`` processes).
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


def _check_inputs(config: BenchmarkConfig) -> tuple[str, Loaded]:
    """Everything that can fail fast, before any long work: output folder, model, data."""
    check_writable_dir(config.out)
    if config.data is None:
        from vsg_sim.synth import default_dataset_root

        root = str(default_dataset_root())
    else:
        root = str(config.data)
    loaded = load_inputs(root, config)
    if not loaded.dataset.split(config.split):
        raise BenchmarkError(f"{root}: the data set has no {config.split!r} split")
    if loaded.truth is None:
        generator = {Need.TRUE_PROBABILITIES, Need.TRUE_FUTURES}
        truthful = [p for p in config.planners if generator & planner_class(p).needs]
        if truthful:
            raise BenchmarkError(
                f"planners {truthful} need the generator's true probabilities "
                "(synthetic_ground_truth.json); this data set has none: leave them out"
            )
    return root, loaded


#: What must agree between a run and the run whose episodes it reuses (the trials, their
#: start poses and seeds, what counts, the noise).
_SAME_TRIALS = ("data", "data_index_sha256", "split", "seed", "n_values", "max_pairs", "protocol")


def check_reusable(folder: Path, options: dict[str, Any]) -> None:
    """Refuse ``reuse_episodes`` from a run with other trials (naming what differs)."""
    from vsg_sim.runtime.journal import read_journal
    from vsg_sim.runtime.run_folder import journal_name

    path = Path(folder) / journal_name("benchmark")
    if not path.is_file():
        raise BenchmarkError(f"reuse_episodes: {path} is not a benchmark run's journal")
    theirs = read_journal(path, "benchmark").header["config"]
    keys = (*_SAME_TRIALS, *NOISE_FIELDS)
    differ = [k for k in keys if json.loads(json.dumps(theirs.get(k))) != json.loads(
        json.dumps(options.get(k), default=str))]  # fmt: skip
    if differ:
        raise BenchmarkError(
            f"reuse_episodes: {folder} ran other trials (differs in: {', '.join(differ)})"
        )


def config_fingerprint(config: BenchmarkConfig, root: str) -> tuple[str, dict[str, Any]]:
    """``(hash, options)``: every option of ``config`` except :data:`NEUTRAL_OPTIONS`, the data
    root, and digests of its ``3RScan.json`` and of the checkpoint / policy when a planner uses
    them (a regenerated data set or a retrained model at the same path is another run)."""
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT

    options = {
        k: v
        for k, v in asdict(config).items()
        if k not in NEUTRAL_OPTIONS and not (k in NOISE_FIELDS and v == 0)
    }
    options["data"] = str(root)
    options["data_index_sha256"] = file_digest(f"{root}/3RScan.json")
    if config.needs(Need.MODEL_PROBABILITIES):
        checkpoint = config.checkpoint or DEFAULT_CHECKPOINT
        options["checkpoint"] = str(checkpoint)
        options["checkpoint_sha256"] = file_digest(checkpoint)
    if config.needs(Need.POLICY):
        from vsg_sim.data.assets import DEFAULT_POLICY

        options["policy_sha256"] = file_digest(config.policy or DEFAULT_POLICY)
    return fingerprint(options)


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
    root, loaded = _check_inputs(config)
    taxonomy = default_taxonomy()
    rates = class_change_rates(loaded.dataset, taxonomy.num_classes, LabelConfig())
    activity = (
        training_activity_prior(loaded.dataset, loaded.predictor, config.protocol, taxonomy)
        if config.needs(Need.ACTIVITY_PRIOR)
        else None
    )
    sight = (
        training_sight_detection(loaded.dataset, config.protocol, env_options(config, loaded))
        if config.needs(Need.SIGHT_DETECTION)
        else None
    )
    config_hash, options = config_fingerprint(config, root)
    if config.reuse_episodes is not None:
        check_reusable(config.reuse_episodes, options)
    with RunFolder(config.out, "benchmark", OUTPUT_FILES) as folder:
        phases["inputs_s"] = time.perf_counter() - t_start
        # before the journal: an executor that cannot be made leaves nothing behind
        ex = (
            executor
            if executor is not None and not isinstance(executor, ExecutorConfig)
            else make_executor(executor, config.workers)
        )
        work = Work(
            WorkerSpec(config, root, rates, activity, sight, loaded), open_context, run_pair
        )
        phases["plan_s"] = 0.0  # a resume plans nothing: its pairs are in the journal

        def plan() -> list[PairJob]:
            t_plan = time.perf_counter()
            jobs = _plan(loaded, config)
            phases["plan_s"] = time.perf_counter() - t_plan
            return jobs

        run = run_journalled(
            folder,
            work=work,
            plan=plan,
            codec=PAIR_CODEC,
            config_hash=config_hash,
            options=options,
            executor=ex,
            guard=guard,
            resume=resume,
            restart=restart,
            progress=progress,
            unit="pair",
        )
        phases["pairs_s"] = time.perf_counter() - t_start - phases["inputs_s"] - phases["plan_s"]
        doc = _document(config, root, run, ex, phases, t_start, sight)
        doc.update(selection_fields(config, loaded))
        results = [e for job in run.tasks for e in run.results[str(job.index)]]
        staging = folder.new_staging()
        write_outputs(
            doc,
            results,
            loaded.dataset,
            replace(config, out=staging),
            run.tasks,
            rates,
            loaded.predictor,
        )
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return doc


def selection_fields(config: BenchmarkConfig, loaded: Loaded) -> dict[str, Any]:
    """``split``, ``selected_on`` (``"none"``: the run chooses nothing) and the model's own
    record (``model_selection``; ``None`` when no planner reads the model)."""
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT
    from vsg_sim.learning.selection import NONE, checkpoint_record

    model = None
    if loaded.predictor is not None:
        model = checkpoint_record(
            loaded.predictor.checkpoint.metadata, config.checkpoint or DEFAULT_CHECKPOINT
        )
    return {
        "split": config.split,
        "selected_on": NONE,
        "selection": "nothing is chosen by the run: planners and their constants are fixed "
        "in code; the model's choices are in model_selection",
        "model_selection": model,
    }


def _plan(loaded: Loaded, config: BenchmarkConfig) -> list[PairJob]:
    """The pairs of a new run (fails before the journal is created when none qualifies)."""
    counter = detectable_change_counter(loaded.dataset, loaded.scan_transforms, config)
    jobs = plan_jobs(loaded.dataset, config, counter)
    if not jobs:
        raise BenchmarkError(
            f"no {config.split!r} pair has at least {min(config.n_values)} changes; lower --n"
        )
    return jobs


def _document(
    config: BenchmarkConfig,
    root: str,
    run: JournalledRun[PairJob, list[EpisodeResult]],
    executor: Executor,
    phases: dict[str, float],
    t_start: float,
    sight_detection: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The results document: the config, the summary with the run's facts, every episode
    (and, when a planner used it, the sight-detection forecast fitted on the training
    split)."""
    jobs = run.tasks
    results = [e for job in jobs for e in run.results[str(job.index)]]
    results.sort(key=lambda r: (r.pair, r.n, config.planners.index(r.planner)))
    summary = summarise(results, config)
    summary["wall_s"] = round(time.perf_counter() - t_start, 1)
    summary["peak_rss_mb"] = round(peak_rss_mb(with_children=True), 1)
    summary["unsupported_n"] = [
        n for n in config.n_values if not any(n in j.n_values for j in jobs)
    ]
    summary["detectability"] = detectability(jobs)
    if sight_detection is not None:
        summary["sight_detection"] = sight_detection
    workers = summarise_workers(r.worker for r in run.records.values())
    summary["run"] = {
        "executor": executor.describe(),
        "pairs": len(jobs),
        "pairs_resumed": run.resumed,
        "workers": workers,
        "worker_peak_rss_mb": max((w["peak_rss_mb"] for w in workers), default=0.0),
        "phases_s": {k: round(v, 2) for k, v in phases.items()},
    }
    return {
        "config": config_to_json(config, root),
        "summary": summary,
        "episodes": [episode_to_json(r) for r in results],
    }
