"""Aggregation, Markdown and figures of the studies (tables expected, futures, context)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from vsg_sim.learning.concordance import WEIGHTINGS
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.expected import (
    BOOTSTRAP_METRICS,
    WITHIN_THRESHOLDS,
    classes_key,
    within_key,
)
from vsg_sim.learning.expected_section import headline
from vsg_sim.learning.experiments.figures import figure_png
from vsg_sim.learning.experiments.tables import fmt, summarize
from vsg_sim.stats import difference_interval

#: Metrics of an expected report aggregated over seeds.
EXPECTED_KEYS: tuple[str, ...] = (
    "auroc",
    "auroc_within_class",
    "log_loss",
    "brier",
    "realised_auroc",
    "realised_auroc_within_class",
)
#: The within-class sensitivity of an expected report (weighting x inclusion threshold, and the
#: realised within-class AUROC weighted by pairs), aggregated over seeds beside them.
SENSITIVITY_KEYS: tuple[str, ...] = (
    *(within_key(w, t) for w in WEIGHTINGS for t in WITHIN_THRESHOLDS),
    "realised_auroc_within_class_pairs",
)
SHORT = {
    "auroc": "E[AUROC]",
    "auroc_within_class": "E[within]",
    "log_loss": "E[log-loss]",
    "brier": "E[Brier]",
    "realised_auroc": "AUROC",
    "realised_auroc_within_class": "within",
}


def aggregate(reports: Sequence[Mapping[str, Mapping[str, float]]]) -> dict[str, Any]:
    """Per variability and :data:`EXPECTED_KEYS` (and :data:`SENSITIVITY_KEYS`, where the
    reports have them): mean / std over the seeds' reports, and the class counts."""
    counts = ["classes_within", "classes", "count", *(classes_key(t) for t in WITHIN_THRESHOLDS)]
    return {
        v: {
            k: summarize([r[v][k] for r in reports])
            for k in (*EXPECTED_KEYS, *SENSITIVITY_KEYS)
            if k in reports[0][v]
        }
        | {k: int(reports[0][v][k]) for k in counts if k in reports[0][v]}
        for v in VARIABILITIES
    }


def seed_differences(
    reports_a: Sequence[Mapping[str, Any]],
    reports_b: Sequence[Mapping[str, Any]],
    reps_a: Sequence[Mapping[str, Any]],
    reps_b: Sequence[Mapping[str, Any]],
    jack_a: Sequence[Mapping[str, Any]] | None = None,
    jack_b: Sequence[Mapping[str, Any]] | None = None,
) -> dict[str, dict[str, dict[str, Any]]]:
    """a - b per variability and :data:`BOOTSTRAP_METRICS`: the seed-mean difference of the
    full-test-set values with the 95% interval of the seed-mean replicate difference (BCa with
    the seeds' jackknife values ``jack_a`` / ``jack_b``, else percentile;
    :func:`vsg_sim.learning.expected.difference_interval`). ``b`` may have one seed (a
    reference predictor): it is used for every seed of ``a``."""
    if (jack_a is None) != (jack_b is None):
        raise ValueError("give the jackknife values of both sides or of neither")
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for v in VARIABILITIES:
        out[v] = {}
        for m in BOOTSTRAP_METRICS:
            pa = np.mean([headline(r, v, m) for r in reports_a])
            pb = np.mean([headline(r, v, m) for r in reports_b])
            jack = (
                None
                if jack_a is None or jack_b is None
                else ([r[v][m] for r in jack_a], [r[v][m] for r in jack_b])
            )
            out[v][m] = difference_interval(
                [r[v][m] for r in reps_a],
                [r[v][m] for r in reps_b],
                float(pa - pb),
                jackknife=jack,
            )
    return out


def cell_diff(c: Mapping[str, Any] | None) -> str:
    """``+0.012 [+0.004, +0.020]`` (``-`` when undefined)."""
    if c is None or c.get("low") is None or not np.isfinite(c["low"]) or c.get("high") is None:
        return "-"
    star = " *" if c["low"] > 0 or c["high"] < 0 else ""
    return f"{c['diff']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]{star}"


def md_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def metric_table(
    rows: Sequence[tuple[str, Mapping[str, Any]]], keys: Sequence[str], extra: Sequence[str] = ()
) -> str:
    """Rows of aggregated reports, columns ``variability metric`` for ``keys`` (+ extra
    columns given per row as the mapping's ``_extra`` list)."""
    head = ["row"] + [f"{v} {SHORT[k]}" for v in VARIABILITIES for k in keys] + list(extra)
    body = []
    for label, agg in rows:
        cells = [fmt(agg[v][k]) for v in VARIABILITIES for k in keys]
        body.append([label, *cells, *agg.get("_extra", [])])
    return md_table(head, body)


def figure(
    panels: Sequence[tuple[str, Callable[[Any], None]]],
    title: str,
    ncols: int = 3,
) -> bytes:
    """PNG bytes of panels ``(title, draw(ax))``, ``ncols`` per row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nrows = (len(panels) + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(5 * ncols, 4.2 * nrows), squeeze=False)
    for ax, (name, draw) in zip(axes.flat, panels, strict=False):
        draw(ax)
        ax.set_title(name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    return figure_png(fig, title)


def mean_std(cell: Mapping[str, Any]) -> tuple[float, float]:
    m, s = cell.get("mean"), cell.get("std")
    return (float("nan") if m is None else m, 0.0 if s is None else s)
