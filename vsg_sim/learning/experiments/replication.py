"""The paper's tables replicated over synthetic data sets (``experiments --data-seeds 0,1,2``).

Each data seed is the default synthetic set generated with that seed
(:func:`vsg_sim.synth.default_dataset_root`); every (data seed, configuration, training seed)
is one task of ONE journalled run (``out/.experiments-replicated-run/``; ``--resume``
continues it), so a replicated run is resumable like a single one. The outputs, committed as
one set:

* ``replication.json``: per data seed the tables' JSON (as ``tableN.json`` of a single run),
  and the summary: per table row and variability the AUROC as the mean over data sets, the
  std BETWEEN data sets (of the per-data-set means over training seeds), the mean
  training-seed std and the mean width of the runs' 95% scene-bootstrap intervals, kept
  apart; for Table I the headline differences (every model - class prior, DeltaVSG - every
  other model), each with ``sign_holds``: the sign of the per-data-set mean difference is the
  same on every data set;
* ``replication.md``: the same as tables.

Stds are sample stds (``ddof=1``; ``None`` with a single value). :func:`spread` is the one
place these statistics are computed (the benchmark's replication uses it too).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import atomic_write_json, atomic_write_text
from vsg_sim.data.fileio import check_writable_dir as _check_writable_dir
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.experiments.paper import distinct_configs, plan_tasks
from vsg_sim.learning.experiments.plan import ORACLE, Plan, build_tables
from vsg_sim.learning.experiments.runs import RunOutcome
from vsg_sim.learning.experiments.study_report import md_table
from vsg_sim.learning.experiments.tables import build_table_json, strict_json
from vsg_sim.learning.experiments.tasks import (
    TASK_CODEC,
    RunContext,
    RunTask,
    TaskResult,
    run_work,
)
from vsg_sim.runtime import (
    Executor,
    JournalledRun,
    LocalExecutor,
    RunFolder,
    SignalGuard,
    fingerprint,
    run_journalled,
)
from vsg_sim.runtime.journal import file_digest

JOB = "experiments-replicated"
OUTPUTS = ("replication.json", "replication.md")
#: The model every Table I model is compared with, and the model compared with every other.
BASELINE = "class_prior"
OURS = "deltavsg"


def _finite(values: Sequence[Any]) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _std(values: Sequence[float]) -> float | None:
    return float(np.std(values, ddof=1)) if len(values) > 1 else None


def spread(
    values: Mapping[Any, Sequence[float | None]],
    intervals: Mapping[Any, Sequence[Sequence[float | None] | None]] | None = None,
    reference: float | None = None,
) -> dict[str, Any]:
    """One figure replicated over data sets, its three kinds of spread kept apart.

    Args:
        values: data set -> the figure of every training seed (``None``: undefined).
        intervals: data set -> the 95% interval ``[low, high]`` of every run (optional).
        reference: the value a claim's sign is taken against (0 for a difference, 0.5 for a
            share); ``None``: no sign.

    Returns:
        ``mean`` (over data sets of the per-data-set means), ``std_between_data_sets``,
        ``mean_training_seed_std``, ``mean_interval_width``, ``data_sets``, ``per_data_seed``
        (mean, training-seed std, values), and with a ``reference``: ``sign`` (``+``, ``-`` or
        ``mixed``) and ``sign_holds`` (the same nonzero sign on every data set).
    """
    per: dict[str, Any] = {}
    means: list[float] = []
    seed_stds: list[float] = []
    widths: list[float] = []
    for key, vals in values.items():
        ok = _finite(vals)
        mean = float(np.mean(ok)) if ok else None
        sd = _std(ok)
        per[str(key)] = {"mean": mean, "training_seed_std": sd, "values": list(vals)}
        if mean is not None:
            means.append(mean)
        if sd is not None:
            seed_stds.append(sd)
        for iv in (intervals or {}).get(key, ()) or ():
            if iv is not None and iv[0] is not None and iv[1] is not None:
                widths.append(float(iv[1]) - float(iv[0]))
    out: dict[str, Any] = {
        "mean": float(np.mean(means)) if means else None,
        "std_between_data_sets": _std(means),
        "mean_training_seed_std": float(np.mean(seed_stds)) if seed_stds else None,
        "mean_interval_width": float(np.mean(widths)) if widths else None,
        "data_sets": len(means),
        "per_data_seed": per,
    }
    if reference is not None:
        signs = {int(np.sign(m - reference)) for m in means}
        out["reference"] = reference
        out["sign"] = "mixed" if len(signs) != 1 else {1: "+", -1: "-", 0: "0"}[signs.pop()]
        out["sign_holds"] = bool(means) and out["sign"] in ("+", "-") and len(means) == len(values)
    return out


def format_spread(cell: Mapping[str, Any] | None, signed: bool = False) -> str:
    """``0.709 ± 0.004 (seeds ± 0.003; CI 0.030)``: mean ± std between data sets, the mean
    training-seed std and the mean interval width (``-`` where undefined)."""
    if cell is None or cell.get("mean") is None:
        return "-"
    lead = f"{cell['mean']:+.3f}" if signed else f"{cell['mean']:.3f}"
    between = cell.get("std_between_data_sets")
    text = lead + (f" ± {between:.3f}" if between is not None else "")
    extra = []
    if cell.get("mean_training_seed_std") is not None:
        extra.append(f"seeds ± {cell['mean_training_seed_std']:.3f}")
    if cell.get("mean_interval_width") is not None:
        extra.append(f"CI {cell['mean_interval_width']:.3f}")
    if extra:
        text += f" ({'; '.join(extra)})"
    if "sign_holds" in cell:
        text += " ✓" if cell["sign_holds"] else " ✗"
    return text


# --- the run ----------------------------------------------------------------------------------


def run_replicated_experiments(
    roots: Mapping[int, Path],
    taxonomy: Taxonomy,
    plan: Plan,
    out: Path,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    executor: Executor | None = None,
    threads: int = 1,
    resume: bool = False,
    restart: bool = False,
) -> dict[str, Any]:
    """Train every distinct configuration of the plan once per (data seed, training seed) as
    tasks of one journalled run; write ``replication.json`` and ``replication.md`` to ``out``.

    Args:
        roots: data seed -> the root of that seed's synthetic set (every one needs its
            ground-truth sidecar: the Bayes oracle row).

    Returns:
        the ``replication.json`` content.
    """
    say = log or (lambda _msg: None)
    if not roots:
        raise ValueError("give at least one data seed")
    out = _check_writable_dir(Path(out))
    t0 = time.perf_counter()
    tables = build_tables(plan)
    configs, names = distinct_configs(tables)
    base = plan_tasks(plan, configs, names, synthetic=True)
    tasks = [replace(t, data_seed=seed) for seed in roots for t in base]
    context = RunContext(
        None,
        taxonomy,
        None,
        plan.max_train_pairs,
        threads,
        plan.split,
        {s: str(r) for s, r in roots.items()},
    )
    config_hash, options = _fingerprint(tasks, roots, plan, threads)
    runner = executor if executor is not None else LocalExecutor()
    with SignalGuard() as guard, RunFolder(out, JOB, OUTPUTS) as folder:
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
        per_seed = _tables_per_data_seed(plan, tables, configs, roots, run.tasks, run.results)
        doc = _document(plan, roots, run, runner.describe(), per_seed, t0)
        markdown = replication_markdown(doc)
        doc["markdown"] = markdown
        staging = folder.new_staging()
        atomic_write_json(staging / "replication.json", strict_json(doc))
        atomic_write_text(staging / "replication.md", markdown)
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return doc


def _document(
    plan: Plan,
    roots: Mapping[int, Path],
    run: JournalledRun[RunTask, TaskResult],
    executor: dict[str, Any],
    per_seed: dict[str, dict[str, Any]],
    t0: float,
) -> dict[str, Any]:
    """The ``replication.json`` content (without its Markdown)."""
    return {
        "data": {str(s): str(r) for s, r in roots.items()},
        "data_seeds": [int(s) for s in roots],
        "training_seeds": list(plan.seeds),
        "command": plan.extra.get("command"),
        "split": plan.split,
        "selected_on": "validation",
        "selection": "each run's epoch, calibration and thresholds on its data set's "
        "validation split; nothing is chosen between rows",
        "quick": plan.quick,
        "runs": len(run.tasks),
        "runs_resumed": run.resumed,
        "executor": executor,
        "summary": summarise(per_seed, plan),
        "per_data_seed": per_seed,
        "seconds": time.perf_counter() - t0,
    }


def _fingerprint(
    tasks: Sequence[RunTask], roots: Mapping[int, Path], plan: Plan, threads: int
) -> tuple[str, dict[str, Any]]:
    """The run's fingerprint: its tasks, every data set (root and digest of its index), the
    budget and the scored split."""
    return fingerprint(
        {
            "tasks": [TASK_CODEC.task_to_json(t) for t in tasks],
            "data": {
                str(s): {"root": str(r), "index_sha256": file_digest(Path(r) / "3RScan.json")}
                for s, r in roots.items()
            },
            "max_train_pairs": plan.max_train_pairs,
            "threads": threads,
            "split": plan.split,
        }
    )


def _run_line(task: RunTask, outcome: RunOutcome) -> str:
    cfg = task.config
    return (
        f"data {task.data_seed} {cfg.model} [{task.label}] seed {cfg.seed}: "
        f"{outcome.epochs_run} epochs in {outcome.seconds:.1f} s, AUROC "
        + ", ".join(f"{v} {outcome.report[v]['auroc']:.3f}" for v in VARIABILITIES)
    )


def _tables_per_data_seed(
    plan: Plan,
    tables: Sequence[Any],
    configs: Mapping[str, Any],
    roots: Mapping[int, Path],
    tasks: Sequence[RunTask],
    results: Mapping[str, Any],
) -> dict[str, dict[str, Any]]:
    """data seed -> table key -> the table's JSON (as a single run writes it)."""
    out: dict[str, dict[str, Any]] = {}
    for seed in roots:
        outcomes: dict[tuple[str, int], RunOutcome] = {}
        oracle: dict[int, RunOutcome] = {}
        for task in tasks:
            if task.data_seed != seed:
                continue
            result = results[task.task_key]
            outcomes[(task.key, task.config.seed)] = result.outcome
            if result.oracle is not None:
                oracle[task.config.seed] = result.oracle
        out[str(seed)] = {
            t.key: build_table_json(t, plan, configs, outcomes, oracle) for t in tables
        }
    return out


def _auroc(row: Mapping[str, Any], var: str) -> list[float | None]:
    return list(row["metrics"][var]["auroc"]["values"]) if row.get("metrics") else []


def _intervals(row: Mapping[str, Any], var: str) -> list[Any]:
    return [None if c is None else c.get(var) for c in row.get("auroc_ci95") or []]


def summarise(per_seed: Mapping[str, Mapping[str, Any]], plan: Plan) -> dict[str, Any]:
    """Per table, row and variability the AUROC's :func:`spread`; Table I's headline
    differences (paired by training seed within a data set) with their signs."""
    seeds = list(per_seed)
    first = per_seed[seeds[0]]
    summary: dict[str, Any] = {}
    for key, table in first.items():
        rows: dict[str, Any] = {}
        for i, row in enumerate(table["rows"]):
            if row.get("metrics") is None:
                continue
            label = row["label"]
            rows[label] = {
                v: spread(
                    {s: _auroc(per_seed[s][key]["rows"][i], v) for s in seeds},
                    {s: _intervals(per_seed[s][key]["rows"][i], v) for s in seeds},
                )
                for v in VARIABILITIES
            }
        summary[key] = {"title": table["title"], "auroc": rows}
    if "table1" in first:
        summary["table1"]["differences"] = _differences(per_seed, plan)
    return summary


def _differences(per_seed: Mapping[str, Mapping[str, Any]], plan: Plan) -> dict[str, Any]:
    rows_of = {
        s: {r["label"]: r for r in t["table1"]["rows"] if r.get("metrics")}
        for s, t in per_seed.items()
    }
    labels = [m for m in plan.models if all(m in r for r in rows_of.values())]
    pairs = [(m, BASELINE) for m in labels if m != BASELINE and BASELINE in labels]
    pairs += [(OURS, m) for m in labels if m not in (OURS, BASELINE) and OURS in labels]
    out: dict[str, Any] = {}
    for a, b in pairs:
        out[f"{a} - {b}"] = {
            v: spread(
                {
                    s: [
                        None if x is None or y is None else x - y
                        for x, y in zip(
                            _auroc(rows[a], v), _paired(_auroc(rows[b], v), plan), strict=True
                        )
                    ]
                    for s, rows in rows_of.items()
                },
                reference=0.0,
            )
            for v in VARIABILITIES
        }
    return out


def _paired(values: list[float | None], plan: Plan) -> list[float | None]:
    """A row's per-seed values, one per training seed (a row with one value, e.g. a
    deterministic model scored once, is used for every seed)."""
    return values if len(values) == len(plan.seeds) else values[:1] * len(plan.seeds)


def replication_markdown(doc: Mapping[str, Any]) -> str:
    """The summary and the per-data-seed AUROCs as Markdown tables."""
    parts = [
        "# The paper's tables over data sets",
        "",
        f"Data seeds {doc['data_seeds']} (the default synthetic set generated with each seed), "
        f"training seeds {doc['training_seeds']}; scored on the {doc['split']} split; each "
        "run's epoch, calibration and thresholds chosen on validation. Command: "
        f"`{doc.get('command')}`",
        "",
        "Each cell: mean over data sets ± std between data sets (of the per-data-set means "
        "over training seeds; ddof=1), then in brackets the mean training-seed std and the "
        "mean width of the runs' 95% scene-bootstrap intervals: three kinds of spread, kept "
        "apart.",
    ]
    for table in doc["summary"].values():
        head = ["row", *(f"{v} AUROC" for v in VARIABILITIES)]
        body = [
            [label, *(format_spread(cells[v]) for v in VARIABILITIES)]
            for label, cells in table["auroc"].items()
        ]
        parts += ["", f"### {table['title']}", "", md_table(head, body)]
        if table.get("differences"):
            body = [
                [label, *(format_spread(cells[v], signed=True) for v in VARIABILITIES)]
                for label, cells in table["differences"].items()
            ]
            parts += [
                "",
                "Headline differences (AUROC, a - b, paired by training seed within a data set; "
                "✓: the sign of the per-data-set mean holds on every data set, ✗: it does not):",
                "",
                md_table(["difference", *VARIABILITIES], body),
            ]
    parts += ["", "### Per data set (Table I AUROC, mean ± std over training seeds)", ""]
    t1 = doc["summary"].get("table1")
    if t1:
        head = ["row"] + [f"data {s} {v}" for s in doc["data_seeds"] for v in VARIABILITIES]
        body = []
        for label, cells in t1["auroc"].items():
            row = [label]
            for s in doc["data_seeds"]:
                for v in VARIABILITIES:
                    c = cells[v]["per_data_seed"].get(str(s), {})
                    m, sd = c.get("mean"), c.get("training_seed_std")
                    row.append(
                        "-"
                        if m is None
                        else f"{m:.3f}" + (f" ± {sd:.3f}" if sd is not None else "")
                    )
            body.append(row)
        parts.append(md_table(head, body))
    if any(ORACLE == r for t in doc["summary"].values() for r in t["auroc"]):
        parts += ["", f"The {ORACLE} row is scored on the reference -> rescan pairs only."]
    return "\n".join(parts) + "\n"
