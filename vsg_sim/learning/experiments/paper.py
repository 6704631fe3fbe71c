"""The driver of the paper's Tables I-IV (with the PR curves and the reliability diagram)."""

from __future__ import annotations

import sys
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
from vsg_sim.learning.experiments.plan import ORACLE, Plan, build_tables, config_key
from vsg_sim.learning.experiments.runs import RunOutcome
from vsg_sim.learning.experiments.tables import build_table_json, strict_json, table_markdown
from vsg_sim.learning.experiments.tasks import (
    LocalRunExecutor,
    RunContext,
    RunExecutor,
    RunTask,
)
from vsg_sim.learning.metrics import Predictions
from vsg_sim.learning.training import TrainConfig
from vsg_sim.runtime import WorkerInfo, summarise_workers


def run_experiments(
    dataset: Dataset,
    taxonomy: Taxonomy,
    plan: Plan,
    out: Path,
    truth: TruthMapping | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    executor: RunExecutor | None = None,
    threads: int = 1,
) -> dict[str, Any]:
    """Train every distinct configuration of the plan once per seed, write the tables
    (Markdown + JSON), ``tables.md``, ``results.json`` and the two PNGs to ``out``.

    Runs are :class:`~vsg_sim.learning.experiments.tasks.RunTask` s mapped by ``executor``
    (default: this process, one after another; ``RayRunExecutor``: on Ray) with ``threads``
    torch threads each; the numbers do not depend on the executor.

    Returns:
        the ``results.json`` content.
    """
    from tqdm.auto import tqdm

    say = log or (lambda _msg: None)
    out = _check_writable_dir(Path(out))
    t0 = time.perf_counter()
    tables = build_tables(plan)
    configs: dict[str, TrainConfig] = {}
    names: dict[str, str] = {}  # config key -> "table1 deltavsg, table2 tau p75, ..."
    for table in tables:
        for row in table.rows:
            if row.config is not None:
                key = config_key(row.config)
                configs.setdefault(key, row.config)
                names[key] = f"{names[key]}, {row.label}" if key in names else row.label
    tasks = plan_tasks(plan, configs, names, truth)
    outcomes: dict[tuple[str, int], RunOutcome] = {}
    oracle: dict[int, RunOutcome] = {}
    first = plan.seeds[0]
    runner = executor if executor is not None else LocalRunExecutor()
    context = RunContext(dataset, taxonomy, truth, plan.max_train_pairs, threads)
    workers: list[WorkerInfo] = []
    task_seconds: list[float] = []
    bar = tqdm(total=len(tasks), desc="experiments", unit="run", disable=not progress)
    for task, result in runner.map_runs(context, tasks):
        outcome, cfg = result.outcome, task.config
        outcomes[(task.key, cfg.seed)] = outcome
        workers.append(result.worker)
        task_seconds.append(round(result.wall_s, 2))
        if result.oracle is not None:
            oracle[cfg.seed] = result.oracle
        bar.update()
        bar.set_postfix_str(f"{cfg.model} [{task.label}] seed {cfg.seed}")
        with tqdm.external_write_mode(file=sys.stderr):
            say(
                f"{cfg.model} [{task.label}] seed {cfg.seed}: {outcome.epochs_run} epochs in "
                f"{outcome.seconds:.1f} s, "
                "test AUROC "
                + ", ".join(f"{v} {outcome.report[v]['auroc']:.3f}" for v in VARIABILITIES)
            )
    bar.close()

    tables_json: dict[str, Any] = {}
    md_parts = []
    for table in tables:
        tj = build_table_json(table, plan, configs, outcomes, oracle)
        tables_json[table.key] = tj
        text = table_markdown(tj)
        atomic_write_json(out / f"{table.key}.json", strict_json(tj))
        atomic_write_text(out / f"{table.key}.md", text)
        md_parts.append(text)

    figures: list[str] = []
    t1 = next((t for t in tables if t.key == "table1"), None)
    if t1 is not None:
        pr = {
            row.label: outcomes[(config_key(row.config), first)].predictions
            for row in t1.rows
            if row.config is not None
        }
        pr_ok = {k: v for k, v in pr.items() if v is not None}
        if pr_ok:
            atomic_write_bytes(
                out / "pr_curves.png",
                plot_pr_curves(pr_ok, f"Test PR curves, all ordered pairs (seed {first})"),
            )
            figures.append("pr_curves.png")
        rel: dict[str, Predictions] = {}
        for name in ("deltavsg", "class_prior"):
            hit = next((r for r in t1.rows if r.label == name and r.config is not None), None)
            if hit is None or hit.config is None:
                continue
            o = outcomes[(config_key(hit.config), first)]
            p = o.reference_predictions if truth is not None else o.predictions
            if p is not None:
                rel[name] = p
        if first in oracle and oracle[first].predictions is not None:
            orc_preds = oracle[first].predictions
            assert orc_preds is not None
            rel[ORACLE] = orc_preds
        if rel:
            where = "reference -> rescan" if truth is not None else "all ordered"
            atomic_write_bytes(
                out / "reliability.png",
                plot_reliability(rel, f"Reliability, test {where} pairs (seed {first})"),
            )
            figures.append("reliability.png")

    header = (
        "# Experiments\n\n"
        f"Data: {plan.extra.get('data', '?')}; seeds {list(plan.seeds)}; "
        f"{'quick' if plan.quick else 'full'} budget. "
        f"Command: `{plan.extra.get('command', '')}`\n"
    )
    markdown = header + "\n" + "\n".join(md_parts)
    atomic_write_text(out / "tables.md", markdown)
    results: dict[str, Any] = {
        "data": plan.extra.get("data"),
        "command": plan.extra.get("command"),
        "seeds": list(plan.seeds),
        "quick": plan.quick,
        "epochs": plan.epochs,
        "patience": plan.patience,
        "max_train_pairs": plan.max_train_pairs,
        "skipped_models": list(plan.skipped),
        "distinct_configs": len(configs),
        "runs": len(tasks),
        "seconds": time.perf_counter() - t0,
        "figures": figures,
        "executor": runner.describe(),
        "workers": summarise_workers(workers),
        "task_seconds": task_seconds,
        "tables": tables_json,
        "markdown": markdown,
    }
    atomic_write_json(out / "results.json", strict_json(results))
    return results


def plan_tasks(
    plan: Plan,
    configs: dict[str, TrainConfig],
    names: dict[str, str],
    truth: TruthMapping | None,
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
            with_oracle = i == 0 and truth is not None and "table1" in plan.tables
            tasks.append(RunTask(key, names[key], cfg, keep, with_oracle))
    return tasks
