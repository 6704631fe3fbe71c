"""``experiments --table misspecification``: trained at one generator setting, scored at another.

Every model (DeltaVSG and the class prior by default) is trained at the study's setting
(:class:`StudyPlan`) on the synthetic set generated at context strength ``s_train``
(:attr:`vsg_sim.synth.SynthConfig.context_strength`; the class prior's rates come from that
set's training split), and the SAME trained model is scored on the study's split (validation
by default, ``--split test`` for the final row) of every test set:

* the set at each ``s_test`` (:data:`TEST_STRENGTHS`): the generator with the same data seed
  drafts the same rooms, reference scans, rescan ids and splits at every strength (only the
  change probabilities and the realised rescans differ; ``tests/learning/
  test_misspecification.py`` checks it), so the rows are the same reference -> rescan pairs
  with the test setting's true probabilities;
* a per-class rate shift: the set at ``s = 1`` with every class's change rates multiplied by
  each of :data:`RATE_SCALES` (:attr:`vsg_sim.synth.SynthConfig.class_rate_scale`).

Rows per (s_train, test set): expected within-class and pooled AUROC of each model (mean +-
std over the seeds) and each model minus the class prior with the 95% paired scene-bootstrap
BCa interval of the seed-mean difference (:func:`seed_differences`, as the expected study);
**negative transfer** is marked where a model is below the class prior with an interval that
excludes zero. The test sets' Bayes oracle and ideal class prior (which knows the test set's
class rates) are recorded beside them. Each training run is one journalled task
(:func:`run_study`; it scores every test set before it is journalled).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.expected import (
    bootstrap_replicates,
    expected_report,
    interval_record,
    jackknife_values,
)
from vsg_sim.learning.experiments.figures import figure_png
from vsg_sim.learning.experiments.studies import (
    IDEAL_PRIOR,
    ORACLE,
    RunScores,
    StudyContext,
    StudyData,
    StudyPlan,
    StudyRun,
    StudyTask,
    run_study,
    variant_root,
)
from vsg_sim.learning.experiments.study_report import (
    aggregate,
    cell_diff,
    md_table,
    seed_differences,
)
from vsg_sim.learning.experiments.tables import fmt, strict_json

MISSPEC_MODELS: tuple[str, ...] = ("deltavsg", "class_prior")
#: The model every other one is compared with.
BASELINE = "class_prior"
TRAIN_STRENGTHS: tuple[float, ...] = (0.5, 1.0, 2.0)
TEST_STRENGTHS: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0)
QUICK_TRAIN_STRENGTHS: tuple[float, ...] = (0.5, 2.0)
QUICK_TEST_STRENGTHS: tuple[float, ...] = (0.0, 2.0)
#: Per-class rate shifts at test (of the set at :data:`RATE_SHIFT_STRENGTH`).
RATE_SCALES: tuple[float, ...] = (0.5, 2.0)
RATE_SHIFT_STRENGTH = 1.0
#: (metric key of a difference, of an aggregated report, short name).
METRICS: tuple[tuple[str, str, str], ...] = (
    ("expected_auroc_within_class", "auroc_within_class", "E[within]"),
    ("expected_auroc", "auroc", "E[AUROC]"),
)
OUTPUTS = ("misspecification.json", "misspecification.md", "misspecification.png")


@dataclass(frozen=True)
class EvalSet:
    """One test setting: a context strength and a per-class rate scale."""

    strength: float
    rate_scale: float = 1.0

    @property
    def label(self) -> str:
        """``s=2`` or ``s=1 rates x0.5``."""
        shift = f" rates x{self.rate_scale:g}" if self.rate_scale != 1.0 else ""
        return f"s={self.strength:g}{shift}"

    def changes(self) -> dict[str, float]:
        """The :class:`vsg_sim.synth.SynthConfig` fields of this setting."""
        return {"context_strength": float(self.strength), "class_rate_scale": self.rate_scale}


def eval_sets(strengths: Sequence[float], rate_scales: Sequence[float]) -> list[EvalSet]:
    """The strength sweep, then the rate shifts at :data:`RATE_SHIFT_STRENGTH`."""
    out = [EvalSet(float(s)) for s in strengths]
    return out + [EvalSet(RATE_SHIFT_STRENGTH, float(r)) for r in rate_scales if r != 1.0]


def run_misspecification_study(
    default: StudyData,
    plan: StudyPlan,
    how: StudyRun,
    train_strengths: Sequence[float] = TRAIN_STRENGTHS,
    tests: Sequence[EvalSet] | None = None,
    models: Sequence[str] = MISSPEC_MODELS,
) -> dict[str, Any]:
    """Train every model at every ``s_train``, score it on every test set; write
    ``misspecification.json``, ``.md`` and ``.png``.

    Raises:
        ValueError: the class prior is not among ``models`` (every row compares with it).
    """
    if BASELINE not in models:
        raise ValueError(f"--table misspecification compares with {BASELINE}; add it to --models")
    tests = list(tests if tests is not None else eval_sets(TEST_STRENGTHS, RATE_SCALES))

    def log(m: str) -> None:
        how.log(f"misspecification: {m}")

    train_roots = [
        variant_root(default.root, log, **EvalSet(float(s)).changes()) for s in train_strengths
    ]
    test_roots = [variant_root(default.root, log, **t.changes()) for t in tests]
    configs = [plan.config(m, seed) for m in models for seed in plan.seeds]
    tasks = [
        StudyTask(root, c, tuple(r for r in test_roots if r != root))
        for root in train_roots
        for c in configs
    ]
    context = StudyContext(default)

    def write(out: Path, runs: list[RunScores]) -> dict[str, Any]:
        cells = []
        for i, s_train in enumerate(train_strengths):
            group = list(zip(tasks, runs, strict=True))[i * len(configs) : (i + 1) * len(configs)]
            for t, root in zip(tests, test_roots, strict=True):
                scored = [(task.config.model, _scores_on(task, r, root)) for task, r in group]
                cells.append(_cell(float(s_train), t, context.data(root), scored, plan))
        references = [
            _references(t, context.data(root), plan)
            for t, root in zip(tests, test_roots, strict=True)
        ]
        doc = _document(default, plan, models, cells, references, tasks, runs)
        return _write(out, doc)

    return run_study("misspecification", context, tasks, how, OUTPUTS, write)


def _scores_on(task: StudyTask, run: RunScores, root: str) -> np.ndarray:
    """(M, 3) scores of ``run`` on the rows of the set at ``root``."""
    if root == task.root:
        return run.scores
    return run.scores_on[task.score_on.index(root)]


def _cell(
    s_train: float,
    test: EvalSet,
    data: StudyData,
    scored: Sequence[tuple[str, np.ndarray]],
    plan: StudyPlan,
) -> dict[str, Any]:
    """One row: every model's aggregated report on ``data`` and each model minus the class
    prior (paired scene-bootstrap BCa), with the negative transfer it shows."""
    reports: dict[str, list[Any]] = {}
    reps: dict[str, list[Any]] = {}
    jack: dict[str, list[Any]] = {}
    for model, scores in scored:
        reports.setdefault(model, []).append(expected_report(scores, data.rows, plan.expected))
        reps.setdefault(model, []).append(bootstrap_replicates(scores, data.rows, plan.expected))
        jack.setdefault(model, []).append(jackknife_values(scores, data.rows, plan.expected))
    diffs = {
        f"{m} - {BASELINE}": seed_differences(
            reports[m], reports[BASELINE], reps[m], reps[BASELINE], jack[m], jack[BASELINE]
        )
        for m in reports
        if m != BASELINE
    }
    negative = [
        f"{label}: {v} {short}"
        for label, per_var in diffs.items()
        for v in VARIABILITIES
        for key, _, short in METRICS
        if _below(per_var[v][key])
    ]
    return {
        "train_strength": s_train,
        "test": test.label,
        "test_strength": test.strength,
        "test_rate_scale": test.rate_scale,
        "rows": {m: aggregate(v) for m, v in reports.items()},
        "differences": diffs,
        "negative_transfer": negative,
    }


def _below(c: dict[str, Any]) -> bool:
    high = c.get("high")
    return high is not None and bool(np.isfinite(high)) and high < 0


def _references(test: EvalSet, data: StudyData, plan: StudyPlan) -> dict[str, Any]:
    """The test set's Bayes oracle and ideal class prior (they read its ground truth)."""
    return {
        "test": test.label,
        "data": str(data.root),
        "scenes": len(data.rows.scene_ids),
        "pairs": len({(k.scene_id, k.target_id) for k in data.keys}),
        "rows": {
            name: aggregate([expected_report(data.references[name], data.rows, plan.expected)])
            for name in (ORACLE, IDEAL_PRIOR)
        },
    }


def _document(
    default: StudyData,
    plan: StudyPlan,
    models: Sequence[str],
    cells: list[dict[str, Any]],
    references: list[dict[str, Any]],
    tasks: Sequence[StudyTask],
    runs: Sequence[RunScores],
) -> dict[str, Any]:
    train_strengths = sorted({c["train_strength"] for c in cells})
    candidates = [f"{m} s_train={s:g}" for s in train_strengths for m in models]
    return {
        "table": "misspecification",
        **plan.provenance(default, candidates),
        "data": plan.extra.get("data"),
        "command": plan.extra.get("command"),
        "setting": plan.setting(),
        "seeds": list(plan.seeds),
        "quick": plan.quick,
        "models": list(models),
        "baseline": BASELINE,
        "train_strengths": train_strengths,
        "tests": [r["test"] for r in references],
        "interval": interval_record(plan.expected, references[0]["scenes"]),
        "cells": cells,
        "test_sets": references,
        "negative_transfer": [
            f"s_train={c['train_strength']:g} -> {c['test']}: {n}"
            for c in cells
            for n in c["negative_transfer"]
        ],
        "runs": [
            {
                "model": t.config.model,
                "seed": t.config.seed,
                "data": t.root,
                "seconds": r.seconds,
                "peak_rss_mb": r.peak_rss_mb,
                "peak_rss_scope": r.peak_rss_scope,
                "epochs_run": r.epochs_run,
            }
            for t, r in zip(tasks, runs, strict=True)
        ],
    }


def _write(out: Path, result: dict[str, Any]) -> dict[str, Any]:
    result["markdown"] = misspecification_markdown(result)
    atomic_write_json(out / "misspecification.json", strict_json(result))
    atomic_write_text(out / "misspecification.md", result["markdown"])
    atomic_write_bytes(out / "misspecification.png", misspecification_figure(result))
    return result


def _metric_table(result: dict[str, Any], key: str, agg_key: str) -> str:
    """Rows (s_train, test set); per variability each model's value and each difference."""
    models = result["models"]
    labels = [f"{m} - {result['baseline']}" for m in models if m != result["baseline"]]
    head = ["s_train", "test"]
    head += [f"{v} {n}" for v in VARIABILITIES for n in (*models, *labels)]
    body = []
    for c in result["cells"]:
        cells = [f"{c['train_strength']:g}", c["test"]]
        for v in VARIABILITIES:
            cells += [fmt(c["rows"][m][v][agg_key]) for m in models]
            cells += [_mark(c["differences"][lab][v][key]) for lab in labels]
        body.append(cells)
    return md_table(head, body)


def _mark(c: dict[str, Any]) -> str:
    return cell_diff(c) + (" **NT**" if _below(c) else "")


def misspecification_markdown(result: dict[str, Any]) -> str:
    iv = result["interval"]
    negative = result["negative_transfer"]
    ref_head = ["test set"] + [
        f"{v} {n} {short}"
        for v in VARIABILITIES
        for n in ("oracle", "ideal prior")
        for _, _, short in METRICS
    ]
    ref_body = [
        [r["test"]]
        + [
            fmt(r["rows"][name][v][agg])
            for v in VARIABILITIES
            for name in (ORACLE, IDEAL_PRIOR)
            for _, agg, _ in METRICS
        ]
        for r in result["test_sets"]
    ]
    parts = [
        "### Misspecification: trained at one setting, scored at another",
        "",
        f"Each model trained on the set at context strength s_train (setting: "
        f"{result['setting']}) and scored on the {result['split']} reference -> rescan pairs "
        "of each test set (the same scenes generated at s_test, or at s = 1 with every "
        "class's rates times x). Expected metrics against the test set's true probabilities, "
        "mean ± std over the seeds; differences: seed-mean difference with the 95% paired "
        f"scene-bootstrap {iv['method']} interval (unit {iv['unit']}, {iv['clusters']} scenes, "
        f"{iv['replicates']} replicates; * excludes zero, **NT** negative transfer: below the "
        f"class prior, interval excluding zero). Command: `{result['command']}`",
        "",
        "Expected within-class AUROC:",
        "",
        _metric_table(result, "expected_auroc_within_class", "auroc_within_class"),
        "",
        "Expected pooled AUROC:",
        "",
        _metric_table(result, "expected_auroc", "auroc"),
        "",
        "Negative transfer: " + ("; ".join(negative) if negative else "none") + ".",
        "",
        "The test sets' Bayes oracle and ideal class prior (both read the test set's ground "
        "truth; the ideal prior knows its class rates):",
        "",
        md_table(ref_head, ref_body),
    ]
    return "\n".join(parts) + "\n"


def _heatmap(result: dict[str, Any], key: str, v: str) -> Callable[[Any], None]:
    s_train = result["train_strengths"]
    tests = result["tests"]
    label = next(f"{m} - {result['baseline']}" for m in result["models"] if m != result["baseline"])
    grid = np.full((len(s_train), len(tests)), np.nan)
    text = {}
    for c in result["cells"]:
        i, j = s_train.index(c["train_strength"]), tests.index(c["test"])
        d = c["differences"][label][v][key]
        grid[i, j] = np.nan if d.get("diff") is None else d["diff"]
        cell = cell_diff(d)
        text[i, j] = cell.split(" [")[0] + (" *" if cell.endswith("*") else "")

    def draw(ax: Any) -> None:
        lim = max(0.01, float(np.nanmax(np.abs(grid))) if np.isfinite(grid).any() else 0.01)
        im = ax.imshow(grid, cmap="RdBu", vmin=-lim, vmax=lim, aspect="auto")
        for (i, j), t in text.items():
            dark = np.isfinite(grid[i, j]) and abs(grid[i, j]) > 0.6 * lim  # white on dark
            ax.text(j, i, t, ha="center", va="center", fontsize=8,
                    color="white" if dark else "black")  # fmt: skip
        ax.set_xticks(range(len(tests)), tests, rotation=30, fontsize=8)
        ax.set_yticks(range(len(s_train)), [f"{s:g}" for s in s_train])
        ax.set_xlabel("test set")
        ax.set_ylabel("s_train")
        ax.figure.colorbar(im, ax=ax, fraction=0.046)
        ax.set_title(f"{label}, {v} {'E[within]' if 'within' in key else 'E[AUROC]'}")

    return draw


def misspecification_figure(result: dict[str, Any]) -> bytes:
    """s_train x test set heatmaps of the position difference to the class prior (expected
    within-class and pooled AUROC; * marks an interval that excludes zero)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for ax, (key, _, _) in zip(axes, METRICS, strict=True):
        _heatmap(result, key, "position")(ax)
    return figure_png(fig, f"Misspecification ({result['split']} pairs, mean over seeds)")
