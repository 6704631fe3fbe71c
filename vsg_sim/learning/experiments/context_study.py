"""``experiments --table context``: what each context factor is worth, and a dose-response.

* **Factor worth**: on the default set, the activity-blind oracle with one context factor of
  the generator switched off (:data:`vsg_sim.synth.CONTEXT_FACTORS`; the per-class scales
  solved again, so the marginals stay) scored with the expected metrics against the TRUE
  probabilities on the reference -> rescan pairs of the study's split (validation by default,
  ``--split test`` for the final row); the drop from the full blind oracle is what that factor
  is worth to a model that sees the graph.
* **Dose-response**: synthetic sets generated at context strengths ``s`` (0: class rates only,
  1: the default, 2: every factor squared; :attr:`vsg_sim.synth.SynthConfig.context_strength`;
  cached per config) with DeltaVSG, the MLP, the LayoutTransformer and the class prior trained
  at the study's setting on each; expected within-class AUROC (and pooled) per ``s``, with the
  activity-blind and Bayes oracles and each set's calibration figures (moved / removed / state
  change rates) beside them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.expected import expected_report
from vsg_sim.learning.experiments.studies import (
    BLIND_ORACLE,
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
    figure,
    md_table,
    mean_std,
    metric_table,
)
from vsg_sim.learning.experiments.tables import fmt, strict_json
from vsg_sim.learning.oracles import blind_oracle_scenes, scores_on_graphs

CONTEXT_MODELS: tuple[str, ...] = ("deltavsg", "mlp", "layout_transformer", "class_prior")
STRENGTHS: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0)
QUICK_STRENGTHS: tuple[float, ...] = (0.0, 1.0)
OUTPUTS = ("context.json", "context.md", "context.png")


def factor_worth(data: StudyData, plan: StudyPlan) -> list[tuple[str, dict[str, Any]]]:
    """(row label, aggregated expected report) of the blind oracle with and without each
    context factor, on ``data``'s rows (the scored split)."""
    from vsg_sim.synth import CONTEXT_FACTORS

    rows = [
        (
            "activity-blind oracle",
            aggregate([expected_report(data.references[BLIND_ORACLE], data.rows, plan.expected)]),
        )
    ]
    for factor in CONTEXT_FACTORS:
        probs = blind_oracle_scenes(data.root, data.taxonomy, without=[factor])
        scores = scores_on_graphs(data.graphs, data.keys, probs)
        rows.append(
            (f"without {factor}", aggregate([expected_report(scores, data.rows, plan.expected)]))
        )
    return rows


def _calibration(data: StudyData) -> dict[str, float]:
    from vsg_sim.synth import calibration_report, load_ground_truth

    rep = calibration_report(data.dataset, load_ground_truth(data.root))
    return {
        k: float(rep[k])
        for k in ("moved_rate", "removed_rate", "state_change_rate", "spearman_moved")
    }


def run_context_study(
    default: StudyData,
    plan: StudyPlan,
    how: StudyRun,
    strengths: Sequence[float] = STRENGTHS,
    models: Sequence[str] = CONTEXT_MODELS,
) -> dict[str, Any]:
    """Score the factors on ``default``, generate (or reuse) a set per strength, train and
    score; write ``context.md``, ``context.json`` and ``context.png``."""
    roots = [
        variant_root(default.root, lambda m: how.log(f"context: {m}"), context_strength=float(s))
        for s in strengths
    ]
    configs = [plan.config(m, seed) for m in models for seed in plan.seeds]
    tasks = [StudyTask(root, c) for root in roots for c in configs]
    context = StudyContext(default)

    def write(out: Path, runs: list[RunScores]) -> dict[str, Any]:
        by_root = [runs[i * len(configs) : (i + 1) * len(configs)] for i in range(len(roots))]
        dose = [
            _dose_entry(s, context.data(root), configs, group, plan)
            for s, root, group in zip(strengths, roots, by_root, strict=True)
        ]
        return _write(out, default, plan, dose)

    return run_study("context", context, tasks, how, OUTPUTS, write)


def _dose_entry(
    strength: float,
    data: StudyData,
    configs: Sequence[Any],
    runs: Sequence[RunScores],
    plan: StudyPlan,
) -> dict[str, Any]:
    """The expected metrics of every model and the reference rows at one context strength."""
    per_model: dict[str, list[Any]] = {}
    for c, r in zip(configs, runs, strict=True):
        per_model.setdefault(c.model, []).append(
            expected_report(r.scores, data.rows, plan.expected)
        )
    entry: dict[str, Any] = {
        "strength": float(strength),
        "data": str(data.root),
        "calibration": _calibration(data),
        "rows": {m: aggregate(v) for m, v in per_model.items()},
    }
    for name in (BLIND_ORACLE, ORACLE):
        entry["rows"][name] = aggregate(
            [expected_report(data.references[name], data.rows, plan.expected)]
        )
    return entry


def _write(
    out: Path, default: StudyData, plan: StudyPlan, dose: list[dict[str, Any]]
) -> dict[str, Any]:
    candidates = [f"{m} s={d['strength']:g}" for d in dose for m in d["rows"]]
    result = {
        "table": "context",
        **plan.provenance(default, candidates),
        "data": plan.extra.get("data"),
        "command": plan.extra.get("command"),
        "setting": plan.setting(),
        "seeds": list(plan.seeds),
        "quick": plan.quick,
        "factor_worth": [{"row": label, **agg} for label, agg in factor_worth(default, plan)],
        "dose_response": dose,
    }
    markdown = context_markdown(result)
    result["markdown"] = markdown
    atomic_write_json(out / "context.json", strict_json(result))
    atomic_write_text(out / "context.md", markdown)
    atomic_write_bytes(out / "context.png", context_figure(result))
    return result


def _drop(full: float | None, without: float | None) -> str:
    return "-" if full is None or without is None else f"{full - without:+.3f}"


def context_markdown(result: dict[str, Any]) -> str:
    worth_rows = [(r["row"], r) for r in result["factor_worth"]]
    full = result["factor_worth"][0]
    drop_rows = []
    for r in result["factor_worth"][1:]:
        cells = [
            _drop(full[v][k]["mean"], r[v][k]["mean"])
            for v in VARIABILITIES
            for k in ("auroc", "auroc_within_class")
        ]
        drop_rows.append([r["row"], *cells])
    strengths = [d["strength"] for d in result["dose_response"]]
    names = list(result["dose_response"][0]["rows"])
    dose_head = ["row"] + [f"{v} s={s:g}" for v in VARIABILITIES for s in strengths]
    dose_body = []
    for n in names:
        cells = [
            fmt(d["rows"][n][v]["auroc_within_class"])
            for v in VARIABILITIES
            for d in result["dose_response"]
        ]
        dose_body.append([n, *cells])
    pooled_body = []
    for n in names:
        cells = [
            fmt(d["rows"][n][v]["auroc"]) for v in VARIABILITIES for d in result["dose_response"]
        ]
        pooled_body.append([n, *cells])
    cal_body = [
        [f"s={d['strength']:g}"]
        + [
            f"{d['calibration'][k]:.4f}"
            for k in ("moved_rate", "removed_rate", "state_change_rate")
        ]
        + [f"{d['calibration']['spearman_moved']:.2f}"]
        for d in result["dose_response"]
    ]
    return (
        "\n".join(
            [
                "### Context factors and context strength",
                "",
                "What each context factor of the generator is worth: the activity-blind oracle with "
                "that factor switched off (class scales re-solved), expected metrics against the "
                f"true probabilities on the {result['split']} reference -> rescan pairs of the "
                "default set.",
                "",
                metric_table(worth_rows, ("auroc", "auroc_within_class")),
                "",
                "Drop from the full activity-blind oracle (its worth):",
                "",
                md_table(
                    ["factor off"]
                    + [f"{v} {m}" for v in VARIABILITIES for m in ("E[AUROC]", "E[within]")],
                    drop_rows,
                ),
                "",
                f"Dose-response, expected within-class AUROC (setting: {result['setting']}; mean ± "
                f"std over the seeds). Command: `{result['command']}`",
                "",
                md_table(dose_head, dose_body),
                "",
                "Expected pooled AUROC at the same strengths:",
                "",
                md_table(dose_head, pooled_body),
                "",
                "Calibration of each set (reference -> rescan object pairs; real 3RScan: moved "
                "0.097, removed 0.021, state changed 0.21):",
                "",
                md_table(["set", "moved", "removed", "state changed", "Spearman moved"], cal_body),
            ]
        )
        + "\n"
    )


def context_figure(result: dict[str, Any]) -> bytes:
    dose = result["dose_response"]
    names = list(dose[0]["rows"])
    s = [d["strength"] for d in dose]

    def panel(v: str, key: str) -> Callable[[Any], None]:
        def draw(ax: Any) -> None:
            for n in names:
                ms = np.array([mean_std(d["rows"][n][v][key]) for d in dose])
                style = "--" if n in (BLIND_ORACLE, ORACLE) else "-"
                ax.errorbar(
                    s, ms[:, 0], yerr=ms[:, 1], marker="o", capsize=3, linestyle=style, label=n
                )
            ax.set_xlabel("context strength s")

        return draw

    panels = [
        (
            f"{v}: {'E[within-class AUROC]' if k == 'auroc_within_class' else 'E[AUROC]'}",
            panel(v, k),
        )
        for k in ("auroc_within_class", "auroc")
        for v in VARIABILITIES
    ]
    return figure(panels, "Dose-response over the generator's context strength")
