"""``experiments --table expected``: every model under the expected metrics, with paired intervals.

The Table I models are trained at the study's setting (:class:`StudyPlan`, default: the best
futures setting) for every seed and scored on the reference -> rescan pairs of the study's
split (validation by default; ``--split test`` for the final row) of the default synthetic set: expected pooled and within-class AUROC, expected log-loss and Brier
(mean +- std over the seeds), the realised-label AUROCs beside them, and the reference rows
(ideal class prior, activity-blind oracle, Bayes oracle). Differences model - class prior,
model - MLP and model - DeltaVSG come with the 95% paired scene-bootstrap BCa interval of the
seed-mean difference (replicates: :func:`vsg_sim.learning.expected.bootstrap_replicates`,
acceleration: :func:`vsg_sim.learning.expected.jackknife_values`); ``*`` marks an interval
that excludes zero. A sensitivity table per variability shows the expected within-class AUROC
with the classes weighted by entries (the default) and by comparable pairs, at each inclusion
threshold of :data:`vsg_sim.learning.expected.WITHIN_THRESHOLDS`, computed from the same draws.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from vsg_sim.learning.concordance import WEIGHTINGS
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.expected import (
    WITHIN_THRESHOLDS,
    WITHIN_WEIGHTING,
    bootstrap_replicates,
    classes_key,
    expected_report,
    interval_record,
    jackknife_values,
    within_key,
)
from vsg_sim.learning.experiments.plan import TABLE1_MODELS
from vsg_sim.learning.experiments.studies import (
    BLIND_ORACLE,
    IDEAL_PRIOR,
    ORACLE,
    RunScores,
    StudyContext,
    StudyData,
    StudyPlan,
    StudyRun,
    StudyTask,
    run_study,
)
from vsg_sim.learning.experiments.study_report import (
    aggregate,
    cell_diff,
    figure,
    fmt,
    md_table,
    mean_std,
    metric_table,
    seed_differences,
)
from vsg_sim.learning.experiments.tables import strict_json

#: Baselines every model is compared with (when they are among the models).
COMPARE_WITH: tuple[str, ...] = ("class_prior", "mlp", "deltavsg")
REFERENCE_ROWS: tuple[str, ...] = (IDEAL_PRIOR, BLIND_ORACLE, ORACLE)
OUTPUTS = ("expected.json", "expected.md", "expected.png")


def run_expected_study(
    data: StudyData,
    plan: StudyPlan,
    how: StudyRun,
    models: Sequence[str] = TABLE1_MODELS,
) -> dict[str, Any]:
    """Train, score and write ``expected.md``, ``expected.json`` and ``expected.png``."""
    configs = [plan.config(m, s) for m in models for s in plan.seeds]
    tasks = [StudyTask(str(data.root), c) for c in configs]

    def write(out: Path, runs: list[RunScores]) -> dict[str, Any]:
        return _write(out, data, plan, models, configs, runs)

    return run_study("expected", StudyContext(data), tasks, how, OUTPUTS, write)


def _write(
    out: Path,
    data: StudyData,
    plan: StudyPlan,
    models: Sequence[str],
    configs: Sequence[Any],
    runs: list[RunScores],
) -> dict[str, Any]:
    reports: dict[str, list[Any]] = {}
    reps: dict[str, list[Any]] = {}
    jack: dict[str, list[Any]] = {}
    meta: dict[str, list[Any]] = {}
    for cfg, r in zip(configs, runs, strict=True):
        reports.setdefault(cfg.model, []).append(
            expected_report(r.scores, data.rows, plan.expected)
        )
        reps.setdefault(cfg.model, []).append(
            bootstrap_replicates(r.scores, data.rows, plan.expected)
        )
        jack.setdefault(cfg.model, []).append(jackknife_values(r.scores, data.rows, plan.expected))
        meta.setdefault(cfg.model, []).append(r)
    for name in REFERENCE_ROWS:
        reports[name] = [expected_report(data.references[name], data.rows, plan.expected)]
    rows_json = {}
    for name, reps_of in reports.items():
        agg = aggregate(reps_of)
        if name in meta:
            agg["seconds"] = [m.seconds for m in meta[name]]
            agg["peak_rss_mb"] = [m.peak_rss_mb for m in meta[name]]
            agg["epochs_run"] = [m.epochs_run for m in meta[name]]
        rows_json[name] = agg
    diffs: dict[str, Any] = {}
    for a, b in comparisons(models):
        diffs[f"{a} - {b}"] = seed_differences(
            reports[a], reports[b], reps[a], reps[b], jack[a], jack[b]
        )
    result = {
        "table": "expected",
        **plan.provenance(data, list(rows_json)),
        "data": plan.extra.get("data"),
        "command": plan.extra.get("command"),
        "setting": plan.setting(),
        "seeds": list(plan.seeds),
        "quick": plan.quick,
        "expected": {
            "draws": plan.expected.draws,
            "bootstrap": plan.expected.bootstrap,
            "bootstrap_draws": plan.expected.bootstrap_draws,
            "min_both": plan.expected.min_both,
            "within_weighting": WITHIN_WEIGHTING,
            "within_thresholds": list(WITHIN_THRESHOLDS),
            "seed": plan.expected.seed,
        },
        "interval": interval_record(plan.expected, len(data.rows.scene_ids)),
        "pairs": len({(k.scene_id, k.target_id) for k in data.keys}),
        "scenes": len(data.rows.scene_ids),
        "rows": rows_json,
        "differences": diffs,
    }
    markdown = expected_markdown(result)
    result["markdown"] = markdown
    atomic_write_json(out / "expected.json", strict_json(result))
    atomic_write_text(out / "expected.md", markdown)
    atomic_write_bytes(out / "expected.png", expected_figure(result))
    return result


def comparisons(models: Sequence[str]) -> list[tuple[str, str]]:
    """(a, b) pairs read as a - b: every model against each of :data:`COMPARE_WITH` present,
    each pair once (a baseline against a later baseline, e.g. deltavsg - mlp)."""
    out = []
    for a in models:
        for b in COMPARE_WITH:
            if b == a or b not in models:
                continue
            if a in COMPARE_WITH and COMPARE_WITH.index(a) < COMPARE_WITH.index(b):
                continue  # the pair appears the other way round
            out.append((a, b))
    return out


def expected_markdown(result: dict[str, Any]) -> str:
    rows = [(name, agg) for name, agg in result["rows"].items()]
    parts = [
        f"### Expected metrics ({result['split']} reference -> rescan pairs)",
        "",
        f"Setting: {result['setting']}. {result['pairs']} pairs of {result['scenes']} "
        f"{result['split']} "
        f"scenes; expected metrics against the generator's true probabilities "
        f"({result['expected']['draws']} seeded outcome draws), mean ± std over the training "
        "seeds; the reference rows read the ground truth. Command: "
        f"`{result['command']}`",
        "",
        metric_table(rows, ("auroc", "auroc_within_class", "log_loss")),
        "",
        "Realised labels (what real data allows) and the expected Brier score:",
        "",
        metric_table(rows, ("realised_auroc", "realised_auroc_within_class", "brier")),
        "",
        *sensitivity_markdown(result),
        _differences_caption(result),
        "",
    ]
    head = ["difference"] + [
        f"{v} {m}" for v in VARIABILITIES for m in ("E[AUROC]", "E[within]", "AUROC")
    ]
    body = []
    for label, per_var in result["differences"].items():
        cells = [
            cell_diff(per_var[v][m])
            for v in VARIABILITIES
            for m in ("expected_auroc", "expected_auroc_within_class", "auroc")
        ]
        body.append([label, *cells])
    parts.append(md_table(head, body))
    return "\n".join(parts) + "\n"


def _differences_caption(result: dict[str, Any]) -> str:
    iv = result.get("interval") or {}
    return (
        f"Differences (seed-mean difference on the full {result.get('split', 'test')} set, "
        "95% paired scene-bootstrap "
        f"{iv.get('method', 'percentile')} interval: unit {iv.get('unit', 'scene')}, "
        f"{iv.get('clusters', result['scenes'])} scenes, "
        f"{iv.get('replicates', result['expected']['bootstrap'])} replicates; within-class "
        f"AUROC at the default, {result['expected'].get('within_weighting', 'entries')}-weighted"
        f", t = {result['expected']['min_both']:g}; * excludes zero):"
    )


def sensitivity_markdown(result: dict[str, Any]) -> list[str]:
    """Per variability, a table of the expected within-class AUROC by class weighting and
    inclusion threshold, with the realised within-class AUROC by weighting beside it."""
    thresholds = result["expected"].get("within_thresholds", list(WITHIN_THRESHOLDS))
    rows = list(result["rows"].items())
    if not rows or within_key("pairs", thresholds[0]) not in rows[0][1][VARIABILITIES[0]]:
        return []
    default = (
        result["expected"].get("within_weighting", "entries"),
        result["expected"]["min_both"],
    )
    out = [
        'Within-class AUROC, sensitivity (docs/learning.md, "Within-class AUROC"): expected, '
        "with the classes weighted by entries or by comparable (positive, negative) pairs and "
        "a class taking part only when P(it shows both outcomes) >= t (t = 0: every class, in "
        "the draws where it shows both), from the same outcome draws; the realised-label "
        "values (every class that shows both outcomes) beside them. ** marks the default.",
        "",
    ]
    for v in VARIABILITIES:
        first = rows[0][1][v]
        counts = ", ".join(f"{first.get(classes_key(t), '?')} at t = {t:g}" for t in thresholds)
        out += [f"{v}: classes taking part {counts} (of {first.get('classes', '?')}).", ""]
        head = ["row"]
        for w in WEIGHTINGS:
            for t in thresholds:
                mark = "**" if (w, t) == default else ""
                head.append(f"{mark}E {w} t={t:g}{mark}")
        head += ["realised entries", "realised pairs"]
        body = []
        for name, agg in rows:
            cells = [fmt(agg[v].get(within_key(w, t))) for w in WEIGHTINGS for t in thresholds]
            cells += [
                fmt(agg[v].get("realised_auroc_within_class")),
                fmt(agg[v].get("realised_auroc_within_class_pairs")),
            ]
            body.append([name, *cells])
        out += [md_table(head, body), ""]
    return out


def expected_figure(result: dict[str, Any]) -> bytes:
    names = list(result["rows"])

    def panel(v: str, key: str) -> Callable[[Any], None]:
        def draw(ax: Any) -> None:
            vals = [mean_std(result["rows"][n][v][key]) for n in names]
            ax.barh(range(len(names)), [m for m, _ in vals], xerr=[s for _, s in vals], label=key)
            ax.set_yticks(range(len(names)), names, fontsize=7)
            ax.invert_yaxis()
            finite = [m for m, _ in vals if m == m]
            if finite:
                ax.set_xlim(max(0.0, min(finite) - 0.05), min(1.0, max(finite) + 0.02))

        return draw

    panels = [
        (f"{v}: {'E[AUROC]' if k == 'auroc' else 'E[within-class AUROC]'}", panel(v, k))
        for k in ("auroc", "auroc_within_class")
        for v in VARIABILITIES
    ]
    return figure(
        panels,
        f"Expected metrics, {result['split']} reference -> rescan pairs (mean ± std over seeds)",
    )
