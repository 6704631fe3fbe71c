"""``experiments --table futures``: the learning curve over the number of futures K.

DeltaVSG, the MLP and the class prior are trained with K = 1, 2, 4, 8, 16, ... labels per
training reference -> rescan pair (the written one and K - 1 futures of the change process,
:mod:`vsg_sim.learning.sampled_outcomes`), everything else at the study's setting, for every seed, and
scored with the expected metrics on the reference -> rescan pairs of the study's split
(validation by default: the study chooses K; ``--split test`` for the final row); beside them
the training time (wall, including building the graphs and calibration) and the peak RSS of
the run (module :mod:`vsg_sim.learning.experiments.studies`). ``best`` names, per model, the K
with the highest expected pooled AUROC averaged over the variabilities (the selection; made on
validation when the study is scored there).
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
    figure,
    mean_std,
    metric_table,
)
from vsg_sim.learning.experiments.tables import strict_json, summarize

FUTURES_MODELS: tuple[str, ...] = ("deltavsg", "mlp", "class_prior")
FUTURES_KS: tuple[int, ...] = (1, 2, 4, 8, 16, 64)
QUICK_KS: tuple[int, ...] = (1, 8)
OUTPUTS = ("futures.json", "futures.md", "futures.png")


def run_futures_study(
    data: StudyData,
    plan: StudyPlan,
    how: StudyRun,
    ks: Sequence[int] = FUTURES_KS,
    models: Sequence[str] = FUTURES_MODELS,
) -> dict[str, Any]:
    """Train, score and write ``futures.md``, ``futures.json`` and ``futures.png``."""
    configs = [plan.config(m, s, futures=k) for m in models for k in ks for s in plan.seeds]
    tasks = [StudyTask(str(data.root), c) for c in configs]

    def write(out: Path, runs: list[RunScores]) -> dict[str, Any]:
        return _write(out, data, plan, ks, configs, runs)

    return run_study("futures", StudyContext(data), tasks, how, OUTPUTS, write)


def _write(
    out: Path,
    data: StudyData,
    plan: StudyPlan,
    ks: Sequence[int],
    configs: Sequence[Any],
    runs: list[RunScores],
) -> dict[str, Any]:
    groups: dict[tuple[str, int], list[Any]] = {}
    for cfg, r in zip(configs, runs, strict=True):
        groups.setdefault((cfg.model, cfg.futures), []).append(
            (expected_report(r.scores, data.rows, plan.expected), r)
        )
    rows = []
    for (model, k), items in groups.items():
        agg = aggregate([rep for rep, _ in items])
        agg["model"], agg["futures"] = model, k
        agg["seconds"] = summarize([r.seconds for _, r in items])
        agg["peak_rss_mb"] = summarize([r.peak_rss_mb for _, r in items])
        agg["peak_rss_scope"] = items[0][1].peak_rss_scope
        agg["epochs_run"] = [r.epochs_run for _, r in items]
        agg["journalled"] = [r.journalled for _, r in items]
        rows.append(agg)
    blind = aggregate([expected_report(data.references[BLIND_ORACLE], data.rows, plan.expected)])
    result = {
        "table": "futures",
        **plan.provenance(data, [f"{r['model']} K={r['futures']}" for r in rows]),
        "best": best_futures(rows),
        "data": plan.extra.get("data"),
        "command": plan.extra.get("command"),
        "setting": plan.setting().replace(
            f"K = {plan.futures} futures per training reference pair", "K futures as in the rows"
        ),
        "seeds": list(plan.seeds),
        "quick": plan.quick,
        "futures": list(ks),
        "rows": rows,
        "activity_blind_oracle": blind,
    }
    markdown = futures_markdown(result)
    result["markdown"] = markdown
    atomic_write_json(out / "futures.json", strict_json(result))
    atomic_write_text(out / "futures.md", markdown)
    atomic_write_bytes(out / "futures.png", futures_figure(result))
    return result


def best_futures(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per model: the K whose expected pooled AUROC, averaged over the variabilities (seed
    means), is the highest, with that figure (models without a defined figure are left out)."""

    def score(row: dict[str, Any]) -> float | None:
        vals = [row[v]["auroc"]["mean"] for v in VARIABILITIES]
        return None if any(x is None for x in vals) else float(np.mean(vals))

    out: dict[str, dict[str, Any]] = {}
    for model in dict.fromkeys(r["model"] for r in rows):
        scored = [(score(r), int(r["futures"])) for r in rows if r["model"] == model]
        ok = [(sc, k) for sc, k in scored if sc is not None]
        if ok:
            sc, k = max(ok, key=lambda t: (t[0], -t[1]))  # ties: the smaller K
            out[model] = {"futures": k, "mean_expected_auroc": sc}
    return out


def _time(agg: dict[str, Any]) -> list[str]:
    s, m = agg["seconds"], agg["peak_rss_mb"]
    return [
        f"{s['mean']:.0f} ± {s['std']:.0f}" if s["n"] > 1 else f"{s['mean']:.0f}",
        f"{m['mean']:.0f}" + (" (process)" if agg["peak_rss_scope"] != "run" else ""),
    ]


def futures_markdown(result: dict[str, Any]) -> str:
    rows = [(f"{r['model']} K={r['futures']}", r | {"_extra": _time(r)}) for r in result["rows"]]
    rows.append(("activity-blind oracle", result["activity_blind_oracle"] | {"_extra": ["", ""]}))
    return (
        "\n".join(
            [
                "### Learning curve over the number of futures K",
                "",
                f"Setting: {result['setting']}. Expected metrics on the {result['split']} "
                "reference -> rescan pairs, mean ± std over the seeds; train s = wall seconds "
                "of training "
                "(graphs, epochs, calibration) on the shared 2-core machine; peak RSS (MB) of "
                f"the run, data set included. Command: `{result['command']}`",
                "",
                metric_table(
                    rows,
                    ("auroc", "auroc_within_class"),
                    extra=("train s", "peak RSS MB"),
                ),
                "",
                "Best K per model (highest E[AUROC] averaged over the variabilities, chosen on "
                f"the {result['split']} split): "
                + (", ".join(f"{m} K={b['futures']}" for m, b in result["best"].items()) or "-")
                + ".",
            ]
        )
        + "\n"
    )


def futures_figure(result: dict[str, Any]) -> bytes:
    models = list(dict.fromkeys(r["model"] for r in result["rows"]))

    ks_all = sorted({r["futures"] for r in result["rows"]})

    def panel(v: str, key: str) -> Callable[[Any], None]:
        def draw(ax: Any) -> None:
            for m in models:
                rs = sorted(
                    (r for r in result["rows"] if r["model"] == m), key=lambda r: r["futures"]
                )
                x = np.log2([r["futures"] for r in rs])  # log2 K on a linear axis: NaN-safe
                ms = np.array([mean_std(r[v][key]) for r in rs])
                ax.errorbar(x, ms[:, 0], yerr=ms[:, 1], marker="o", capsize=3, label=m)
            b = mean_std(result["activity_blind_oracle"][v][key])[0]
            if b == b:
                ax.axhline(b, color="grey", linestyle="--", label="activity-blind oracle")
            ax.set_xticks(np.log2(ks_all), [str(k) for k in ks_all])
            ax.set_xlabel("futures K per training reference pair")

        return draw

    panels = [
        (f"{v}: {'E[AUROC]' if k == 'auroc' else 'E[within-class AUROC]'}", panel(v, k))
        for k in ("auroc", "auroc_within_class")
        for v in VARIABILITIES
    ]
    return figure(panels, f"Training on K futures ({result['split']} reference -> rescan pairs)")
