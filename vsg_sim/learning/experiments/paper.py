"""The driver of the paper's Tables I-IV (with the PR curves and the reliability diagram).

The runs are tasks of the runtime (:mod:`vsg_sim.learning.experiments.tasks`): each finished
run is journalled in ``out/.experiments-run/`` as it finishes, ``resume=True`` continues an
interrupted run (only the missing runs train), and the outputs are written as one set
(staged, then committed under ``manifest.json``), never mixed with an earlier run's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from vsg_sim.data.fileio import check_writable_dir as _check_writable_dir
from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import TruthMapping
from vsg_sim.learning.embedding import VARIABILITIES, EmbeddingConfig
from vsg_sim.learning.experiments.figures import plot_pr_curves, plot_reliability
from vsg_sim.learning.experiments.plan import ORACLE, Plan, Table, build_tables, config_key
from vsg_sim.learning.experiments.runs import RunOutcome
from vsg_sim.learning.experiments.tables import build_table_json, strict_json, table_markdown
from vsg_sim.learning.experiments.tasks import (
    TASK_CODEC,
    RunContext,
    RunTask,
    TaskResult,
    run_work,
)
from vsg_sim.learning.metrics import Predictions
from vsg_sim.learning.training import TrainConfig
from vsg_sim.runtime import (
    Executor,
    JournalledRun,
    LocalExecutor,
    RunFolder,
    SignalGuard,
    fingerprint,
    run_journalled,
    summarise_workers,
)

#: Every output besides the per-table ``tableN.md`` / ``tableN.json``.
FIXED_OUTPUTS = ("tables.md", "results.json", "pr_curves.png", "reliability.png")


def run_experiments(
    dataset: Dataset,
    taxonomy: Taxonomy,
    plan: Plan,
    out: Path,
    truth: TruthMapping | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    executor: Executor | None = None,
    threads: int = 1,
    resume: bool = False,
    restart: bool = False,
) -> dict[str, Any]:
    """Train every distinct configuration of the plan once per seed, write the tables
    (Markdown + JSON), ``tables.md``, ``results.json`` and the two PNGs to ``out`` as one set.

    Runs are :class:`~vsg_sim.learning.experiments.tasks.RunTask` s mapped by ``executor``
    (default: this process, one after another) with ``threads`` torch threads each; the
    numbers do not depend on the executor. ``resume`` continues the run journalled in ``out``
    (the same plan and data), ``restart`` discards an interrupted one.

    Returns:
        the ``results.json`` content.
    """
    say = log or (lambda _msg: None)
    out = _check_writable_dir(Path(out))
    t0 = time.perf_counter()
    tables = build_tables(plan)
    configs, names = distinct_configs(tables)
    tasks = plan_tasks(plan, configs, names, truth is not None)
    runner = executor if executor is not None else LocalExecutor()
    context = RunContext(dataset, taxonomy, truth, plan.max_train_pairs, threads, plan.split)
    config_hash, options = fingerprint(
        {
            "tasks": [TASK_CODEC.task_to_json(t) for t in tasks],
            "data": plan.extra.get("data"),
            "scenes": len(dataset),
            "taxonomy": dataset.taxonomy_digest,
            "truth": truth is not None,
            "max_train_pairs": plan.max_train_pairs,
            "threads": threads,
            "split": plan.split,
        }
    )
    outputs = [f"{t.key}.{ext}" for t in tables for ext in ("json", "md")] + list(FIXED_OUTPUTS)
    with SignalGuard() as guard, RunFolder(out, "experiments", outputs) as folder:
        run = run_journalled(
            folder,
            work=run_work(context),
            plan=lambda: tasks,
            codec=TASK_CODEC,
            config_hash=config_hash,
            options=options,
            executor=runner,
            guard=guard,
            resume=resume,
            restart=restart,
            progress=progress,
            unit="run",
            on_outcome=lambda task, result: say(_run_line(task, result.outcome)),
        )
        staging = folder.new_staging()
        results = write_outputs(staging, plan, tables, configs, run, truth)
        results["seconds"] = time.perf_counter() - t0
        results["executor"] = runner.describe()
        atomic_write_json(staging / "results.json", strict_json(results))
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return results


def distinct_configs(tables: list[Table]) -> tuple[dict[str, TrainConfig], dict[str, str]]:
    """The distinct configurations of the tables (by :func:`config_key`) and the rows each
    serves ("table1 deltavsg, table2 tau p75, ...")."""
    configs: dict[str, TrainConfig] = {}
    names: dict[str, str] = {}
    for table in tables:
        for row in table.rows:
            if row.config is not None:
                key = config_key(row.config)
                configs.setdefault(key, row.config)
                names[key] = f"{names[key]}, {row.label}" if key in names else row.label
    return configs, names


def _run_line(task: RunTask, outcome: RunOutcome) -> str:
    cfg = task.config
    return (
        f"{cfg.model} [{task.label}] seed {cfg.seed}: {outcome.epochs_run} epochs in "
        f"{outcome.seconds:.1f} s, AUROC "
        + ", ".join(f"{v} {outcome.report[v]['auroc']:.3f}" for v in VARIABILITIES)
    )


def write_outputs(
    out: Path,
    plan: Plan,
    tables: list[Table],
    configs: dict[str, TrainConfig],
    run: JournalledRun[RunTask, TaskResult],
    truth: TruthMapping | None,
) -> dict[str, Any]:
    """The tables, ``tables.md`` and the figures in ``out``; returns the results document
    (``results.json`` is the caller's, with the run's timing)."""
    outcomes: dict[tuple[str, int], RunOutcome] = {}
    oracle: dict[int, RunOutcome] = {}
    for task in run.tasks:
        result = run.results[task.task_key]
        outcomes[(task.key, task.config.seed)] = result.outcome
        if result.oracle is not None:
            oracle[task.config.seed] = result.oracle
    tables_json: dict[str, Any] = {}
    md_parts = []
    for table in tables:
        tj = build_table_json(table, plan, configs, outcomes, oracle)
        tables_json[table.key] = tj
        text = table_markdown(tj)
        atomic_write_json(out / f"{table.key}.json", strict_json(tj))
        atomic_write_text(out / f"{table.key}.md", text)
        md_parts.append(text)
    figures = write_figures(out, plan, tables, outcomes, oracle, truth is not None)
    header = (
        "# Experiments\n\n"
        f"Data: {plan.extra.get('data', '?')}; seeds {list(plan.seeds)}; "
        f"{'quick' if plan.quick else 'full'} budget; scored on the {plan.split} split, each "
        "run's epoch, calibration and thresholds chosen on validation. "
        f"Command: `{plan.extra.get('command', '')}`\n"
    )
    markdown = header + "\n" + "\n".join(md_parts)
    atomic_write_text(out / "tables.md", markdown)
    return {
        "data": plan.extra.get("data"),
        "command": plan.extra.get("command"),
        "split": plan.split,
        "selected_on": "validation",
        "selection": "each run's epoch, calibration and thresholds on the validation split "
        "(per row: selected_on, selection); nothing is chosen between rows",
        "seeds": list(plan.seeds),
        "quick": plan.quick,
        "epochs": plan.epochs,
        "patience": plan.patience,
        "max_train_pairs": plan.max_train_pairs,
        "skipped_models": list(plan.skipped),
        "distinct_configs": len(configs),
        "runs": len(run.tasks),
        "runs_resumed": run.resumed,
        "figures": figures,
        "workers": summarise_workers(r.worker for r in run.records.values()),
        "task_seconds": [round(run.records[t.task_key].wall_s, 2) for t in run.tasks],
        "tables": tables_json,
        "markdown": markdown,
    }


def write_figures(
    out: Path,
    plan: Plan,
    tables: list[Table],
    outcomes: dict[tuple[str, int], RunOutcome],
    oracle: dict[int, RunOutcome],
    synthetic: bool,
) -> list[str]:
    """``pr_curves.png`` (Table I models, first seed) and ``reliability.png`` (DeltaVSG, the
    class prior and, on synthetic data, the Bayes oracle); returns the names written."""
    figures: list[str] = []
    first = plan.seeds[0]
    t1 = next((t for t in tables if t.key == "table1"), None)
    if t1 is None:
        return figures
    pr = {
        row.label: outcomes[(config_key(row.config), first)].predictions
        for row in t1.rows
        if row.config is not None
    }
    pr_ok = {k: v for k, v in pr.items() if v is not None}
    if pr_ok:
        atomic_write_bytes(
            out / "pr_curves.png",
            plot_pr_curves(
                pr_ok, f"{plan.split.capitalize()} PR curves, all ordered pairs (seed {first})"
            ),
        )
        figures.append("pr_curves.png")
    rel: dict[str, Predictions] = {}
    for name in ("deltavsg", "class_prior"):
        hit = next((r for r in t1.rows if r.label == name and r.config is not None), None)
        if hit is None or hit.config is None:
            continue
        o = outcomes[(config_key(hit.config), first)]
        p = o.reference_predictions if synthetic else o.predictions
        if p is not None:
            rel[name] = p
    if first in oracle and oracle[first].predictions is not None:
        orc_preds = oracle[first].predictions
        assert orc_preds is not None
        rel[ORACLE] = orc_preds
    if rel:
        where = "reference -> rescan" if synthetic else "all ordered"
        atomic_write_bytes(
            out / "reliability.png",
            plot_reliability(rel, f"Reliability, {plan.split} {where} pairs (seed {first})"),
        )
        figures.append("reliability.png")
    return figures


def plan_tasks(
    plan: Plan,
    configs: dict[str, TrainConfig],
    names: dict[str, str],
    synthetic: bool,
) -> list[RunTask]:
    """One task per (distinct configuration, seed), seeds outer; the first task of each seed
    also scores the Bayes oracle (Table I on synthetic data); the first seed's runs with the
    default embedding keep their predictions for the figures."""
    tasks = []
    first = plan.seeds[0]
    for seed in plan.seeds:
        for i, key in enumerate(configs):
            cfg = replace(configs[key], seed=seed)
            keep = seed == first and cfg.embedding == EmbeddingConfig()
            with_oracle = i == 0 and synthetic and "table1" in plan.tables
            tasks.append(RunTask(key, names[key], cfg, keep, with_oracle))
    return tasks
