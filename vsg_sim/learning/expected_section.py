"""The expected-metrics section of an evaluation: every model's report, paired differences.

:func:`expected_section` is what ``python -m vsg_sim.evaluate`` reports on synthetic data
(the metrics of :mod:`vsg_sim.learning.expected` with BCa intervals of the differences,
:mod:`vsg_sim.stats`); :func:`format_expected` prints it; :func:`headline` reads
one figure of a report.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vsg_sim.learning.concordance import WEIGHTINGS
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.expected import (
    BOOTSTRAP_METRICS,
    WITHIN_THRESHOLDS,
    WITHIN_WEIGHTING,
    ExpectedConfig,
    TruthRows,
    bootstrap_replicates,
    expected_report,
    interval_record,
    jackknife_values,
    within_key,
)
from vsg_sim.stats import difference_interval

__all__ = ["expected_section", "format_expected", "headline"]


def expected_section(
    scores: Mapping[str, np.ndarray],
    rows: TruthRows,
    config: ExpectedConfig | None = None,
    differences: Sequence[tuple[str, str]] = (),
) -> dict[str, Any]:
    """Expected reports of every named score set (M, 3) and the BCa scene-bootstrap intervals
    of the named differences ``(a, b)`` (a - b), per variability and
    :data:`BOOTSTRAP_METRICS`."""
    config = config or ExpectedConfig()
    reports = {name: expected_report(s, rows, config) for name, s in scores.items()}
    needed = sorted({n for pair in differences for n in pair})
    unknown = [n for n in needed if n not in scores]
    if unknown:
        raise ValueError(f"differences name unknown score sets {unknown}; known: {list(scores)}")
    reps = {n: bootstrap_replicates(scores[n], rows, config) for n in needed}
    jack = {n: jackknife_values(scores[n], rows, config) for n in needed}
    diffs: dict[str, Any] = {}
    for a, b in differences:
        diffs[f"{a} - {b}"] = {
            var: {
                m: difference_interval(
                    reps[a][var][m],
                    reps[b][var][m],
                    headline(reports[a], var, m) - headline(reports[b], var, m),
                    jackknife=(jack[a][var][m], jack[b][var][m]),
                )
                for m in BOOTSTRAP_METRICS
            }
            for var in VARIABILITIES
        }
    return {
        "config": {
            "draws": config.draws,
            "seed": config.seed,
            "min_both": config.min_both,
            "within_weighting": WITHIN_WEIGHTING,
            "bootstrap": config.bootstrap,
            "bootstrap_draws": config.bootstrap_draws,
        },
        "interval": interval_record(config, len(rows.scene_ids)),
        "scenes": len(rows.scene_ids),
        "entries": [int(rows.mask[:, k].sum()) for k in range(len(VARIABILITIES))],
        "reports": reports,
        "differences": diffs,
    }


def headline(report: Mapping[str, Mapping[str, float]], var: str, metric: str) -> float:
    """The full-test-set value of a :data:`BOOTSTRAP_METRICS` name in an expected report
    (``auroc`` / ``auroc_within_class``: realised; ``expected_*``: expected)."""
    key = {
        "auroc": "realised_auroc",
        "auroc_within_class": "realised_auroc_within_class",
        "expected_auroc": "auroc",
        "expected_auroc_within_class": "auroc_within_class",
    }[metric]
    return float(report[var][key])


def format_expected(section: Mapping[str, Any]) -> str:
    """Text tables of :func:`expected_section`: one line per score set, the within-class
    sensitivity, then the differences."""
    cols = (("auroc", "AUROC"), ("auroc_within_class", "within"), ("log_loss", "logloss"))
    head = "".join(f" | {v[:5]} {c}" for v in VARIABILITIES for _, c in cols)
    lines = [
        "expected metrics against the true probabilities (Monte Carlo, "
        f"{section['config']['draws']} draws):",
        f"{'':26s}{head}",
    ]
    for name, rep in section["reports"].items():
        cells = "".join(
            f" | {rep[v][c]:.3f}".ljust(len(f" | {v[:5]} {s}"))
            for v in VARIABILITIES
            for c, s in cols
        )
        lines.append(f"{name[:26]:26s}{cells}")
    lines.append(
        "\nexpected within-class AUROC by class weighting and inclusion threshold t "
        f"(P(both outcomes) >= t; default: {WITHIN_WEIGHTING}, "
        f"t = {section['config']['min_both']:g}):"
    )
    thr = "/".join(f"{t:g}" for t in WITHIN_THRESHOLDS)
    for name, rep in section["reports"].items():
        parts = []
        for v in VARIABILITIES:
            vals = "; ".join(
                f"{w} " + "/".join(f"{rep[v][within_key(w, t)]:.3f}" for t in WITHIN_THRESHOLDS)
                for w in WEIGHTINGS
            )
            parts.append(f"{v} {vals}")
        lines.append(f"  {name[:26]:26s} t = {thr}: " + " | ".join(parts))
    interval = section.get("interval", {})
    for label, per_var in section["differences"].items():
        lines.append(
            f"\n{label} (95% paired scene-bootstrap {interval.get('method', '')} interval, "
            f"{interval.get('clusters', '?')} scenes, {interval.get('replicates', '?')} "
            "replicates):"
        )
        for var, cells in per_var.items():
            lines.append(
                f"  {var:9s}"
                + "; ".join(
                    f"{m} {c['diff']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]"
                    for m, c in cells.items()
                )
            )
    return "\n".join(lines)
