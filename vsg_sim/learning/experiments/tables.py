"""Aggregation over seeds and the tables' JSON and Markdown.

Every row records what was chosen for it and where (``selected_on``, ``selection``: the
epoch, calibration and thresholds of each run, on validation; :mod:`vsg_sim.learning.selection`)
and, per seed, the 95% scene-bootstrap interval of its AUROC (``auroc_ci95``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.experiments.plan import (
    JSON_METRICS,
    ORACLE,
    TABLE_METRICS,
    Plan,
    Table,
    config_key,
)
from vsg_sim.learning.experiments.runs import RunOutcome
from vsg_sim.learning.selection import training_record
from vsg_sim.learning.training import TrainConfig


def _finite(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def summarize(values: Sequence[float]) -> dict[str, Any]:
    """``{"mean", "std", "n", "values"}`` over the finite values (None where there are none)."""
    vals = [float(v) for v in values]
    ok = [v for v in vals if math.isfinite(v)]
    return {
        "mean": float(np.mean(ok)) if ok else None,
        "std": float(np.std(ok)) if ok else None,
        "n": len(ok),
        "values": [_finite(v) for v in vals],
    }


def row_metrics(reports: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per variability and metric of :data:`JSON_METRICS`: mean / std over the seeds' reports."""
    return {
        v: {m: summarize([r[v].get(m, float("nan")) for r in reports]) for m in JSON_METRICS}
        for v in VARIABILITIES
    }


def fmt(cell: Mapping[str, Any] | None) -> str:
    """``0.812 ± 0.010`` (``-`` where undefined; the std only with several seeds)."""
    if cell is None or cell.get("mean") is None:
        return "-"
    if cell["n"] > 1:
        return f"{cell['mean']:.3f} ± {cell['std']:.3f}"
    return f"{cell['mean']:.3f}"


def markdown_table(table_json: Mapping[str, Any], part: str = "rows") -> str:
    """A Markdown table of one JSON table (``part``: ``rows`` or ``reference_rows``)."""
    head = ["row"] + [f"{v} {short}" for v in VARIABILITIES for _, short in TABLE_METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in table_json[part]:
        if row.get("metrics") is None:
            cells = [row.get("note") or "skipped"] + [""] * (len(head) - 2)
        else:
            cells = [fmt(row["metrics"][v][m]) for v in VARIABILITIES for m, _ in TABLE_METRICS]
        lines.append("| " + " | ".join([row["label"], *cells]) + " |")
    return "\n".join(lines)


def table_markdown(table_json: Mapping[str, Any]) -> str:
    """Title, note and the Markdown table(s) of one table."""
    parts = [f"### {table_json['title']}", "", table_json["note"], "", markdown_table(table_json)]
    if table_json.get("reference_rows"):
        split = str(table_json.get("split", "test"))
        parts += [
            "",
            f"{split.capitalize()} reference -> rescan pairs only (where the Bayes oracle is "
            "defined):",
            "",
            markdown_table(table_json, "reference_rows"),
        ]
    return "\n".join(parts) + "\n"


def budget_note(plan: Plan, n_seeds: int) -> str:
    budget = (
        f"--quick: {plan.epochs} epochs (patience {plan.patience}), a seeded subset of "
        f"{plan.max_train_pairs} training pairs"
        if plan.quick
        else f"up to {plan.epochs} epochs (patience {plan.patience})"
        + (
            f", a seeded subset of {plan.max_train_pairs} training pairs"
            if plan.max_train_pairs
            else ""
        )
    )
    return (
        f"Mean ± std (ddof=0) over {n_seeds} seed(s); accuracy and F1 at the per-variability "
        f"threshold chosen on validation; {budget}."
    )


def row_json(
    label: str,
    config: TrainConfig | None,
    outcomes: Sequence[RunOutcome],
    note: str = "",
    reference: bool = False,
) -> dict[str, Any]:
    if config is None:
        return {"label": label, "note": note, "metrics": None}
    reps = [o.reference_report if reference else o.report for o in outcomes]
    ok = [r for r in reps if r is not None]
    return {
        "label": label,
        "note": note,
        "model": config.model,
        "config": config.to_dict() | {"seed": None},
        **training_record(config),
        "metrics": row_metrics(ok) if ok else None,
        "auroc_ci95": None if reference else [o.auroc_ci95 for o in outcomes],
        "seconds": summarize([o.seconds for o in outcomes]),
        "epochs_run": [o.epochs_run for o in outcomes],
        "best_epoch": [o.best_epoch for o in outcomes],
        "train_pairs": outcomes[0].train_pairs if outcomes else 0,
        "tau_m": summarize([o.tau_m for o in outcomes]),
    }


def build_table_json(
    table: Table,
    plan: Plan,
    configs: Mapping[str, TrainConfig],
    outcomes: Mapping[tuple[str, int], RunOutcome],
    oracle: Mapping[int, RunOutcome],
) -> dict[str, Any]:
    rows = []
    ref_rows = []
    for row in table.rows:
        runs = (
            [outcomes[(config_key(row.config), s)] for s in plan.seeds]
            if row.config is not None
            else []
        )
        rows.append(row_json(row.label, row.config, runs, row.note))
        if table.key == "table1" and oracle and row.config is not None:  # reference pairs
            ref_rows.append(row_json(row.label, row.config, runs, row.note, reference=True))
    if table.key == "table1" and oracle:
        orc = [oracle[s] for s in plan.seeds if s in oracle]
        note = f"{plan.split} reference -> rescan pairs only (the generator's true probabilities)"
        oracle_cfg = plan.base("bayes_oracle")
        rows.append(row_json(ORACLE, oracle_cfg, orc, note))
        ref_rows.append(row_json(ORACLE, oracle_cfg, orc, note, reference=True))
    return {
        "key": table.key,
        "title": table.title,
        "note": budget_note(plan, len(plan.seeds))
        + (
            f" The {ORACLE} row of the first table is scored on the {plan.split} reference -> "
            "rescan pairs only."
            if table.key == "table1" and oracle
            else ""
        ),
        "split": plan.split,
        "selected_on": "validation",
        "seeds": list(plan.seeds),
        "variabilities": list(VARIABILITIES),
        "columns": [m for m, _ in TABLE_METRICS],
        "rows": rows,
        "reference_rows": ref_rows,
    }


def strict_json(obj: Any) -> Any:
    """NaN / inf -> None, tuples -> lists (strict JSON)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [strict_json(v) for v in obj]
    return obj
