"""Scores, reference-clustered bootstrap and outputs of ``experiments --table real``.

See :mod:`~vsg_sim.learning.experiments.real_study` for the protocol. Everything written is an
aggregate (AUROCs, intervals, counts, timings): no scan id, object or per-object score of the
public files leaves the journal.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.data.fileio import atomic_write_json, atomic_write_text
from vsg_sim.data.labels import INSTANCE, POSITION
from vsg_sim.learning.concordance import concordance, pooled_auroc, rank_index, within_class_auroc
from vsg_sim.learning.expected import ExpectedConfig, scene_multiplicities
from vsg_sim.learning.experiments.real_data import RealRows
from vsg_sim.learning.experiments.study_report import md_table
from vsg_sim.learning.experiments.tables import strict_json, summarize

#: The variabilities the real labels define (3RScan.json has no state changes).
REAL_VARIABILITIES: tuple[tuple[str, int], ...] = (("position", POSITION), ("instance", INSTANCE))
METRICS: tuple[str, ...] = ("auroc", "auroc_within_class")
_CHUNK = 256  # bootstrap replicates per concordance call


def column_aurocs(
    scores: np.ndarray, y: np.ndarray, groups: np.ndarray, weights: np.ndarray | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pooled and within-group AUROC of one column's defined entries, (R,) each: one row per
    weighting ``weights`` (R, n) (the entry multiplicities of bootstrap replicates), or one
    row (every entry once) when ``weights`` is None."""
    w = np.ones((1, len(y))) if weights is None else np.atleast_2d(weights)
    yf = y.astype(np.float64)[None, :]
    pooled_index, within_index = rank_index(scores), rank_index(scores, groups)
    pooled, within = [], []
    for start in range(0, len(w), _CHUNK):
        wc = w[start : start + _CHUNK]
        pos, neg = wc * yf, wc * (1.0 - yf)
        pooled.append(pooled_auroc(*concordance(pooled_index, pos, neg)))
        within.append(within_class_auroc(*concordance(within_index, pos, neg)))
    return np.concatenate(pooled), np.concatenate(within)


def _percentile(values: np.ndarray, level: float) -> tuple[float | None, float | None, int]:
    v = values[np.isfinite(values)]
    if not len(v):
        return None, None, 0
    lo, hi = np.quantile(v, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi), len(v)


def _coverage(rows: RealRows, k: int, groups: np.ndarray) -> dict[str, Any]:
    """How much of a column the within-class AUROC sees: classes and (class, fold) groups with
    both outcomes, and the share of entries in them."""
    m = rows.mask[:, k]
    y, cls, grp = rows.y[m, k], rows.classes[m], groups[m]

    def both(keys: np.ndarray) -> tuple[int, float]:
        uniq, inv = np.unique(keys, return_inverse=True)
        pos = np.bincount(inv, weights=y.astype(float), minlength=len(uniq))
        cnt = np.bincount(inv, minlength=len(uniq))
        ok = (pos > 0) & (pos < cnt)
        return int(ok.sum()), float(cnt[ok].sum() / max(len(y), 1))

    n_cls, share_cls = both(cls)
    n_grp, share_grp = both(grp)
    return {
        "classes": len(np.unique(cls)),
        "classes_with_both_outcomes": n_cls,
        "entry_share_of_those_classes": share_cls,
        "class_fold_groups_with_both_outcomes": n_grp,
        "entry_share_of_those_groups": share_grp,
    }


@dataclass(frozen=True)
class Bootstrap:
    """The reference-clustered bootstrap: replicates, seed of the multiplicities, coverage."""

    replicates: int
    seed: int
    level: float


def score_real(
    rows: RealRows,
    scores: Mapping[str, Sequence[np.ndarray]],
    folds: Sequence[np.ndarray],
    num_folds: int,
    bootstrap: Bootstrap,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """(rows, differences, coverage) of the results document.

    Args:
        rows: the labelled rows.
        scores: model -> per seed (M, 3) held-out scores; the last model is the baseline that
            every other one is compared with (model - baseline).
        folds: per seed, (S,) the fold of every reference.
        num_folds: K.
        bootstrap: the interval's settings.
    """
    mult = scene_multiplicities(
        len(folds[0]),
        ExpectedConfig(bootstrap=bootstrap.replicates, seed=bootstrap.seed),
    )
    point: dict[str, dict[str, dict[str, list[float]]]] = {}
    reps: dict[str, dict[str, dict[str, list[np.ndarray]]]] = {}
    coverage: dict[str, list[dict[str, Any]]] = {}
    for s, fold_of in enumerate(folds):
        groups = rows.classes * num_folds + fold_of[rows.scene]
        for model, per_seed in scores.items():
            for var, k in REAL_VARIABILITIES:
                m = rows.mask[:, k]
                args = (per_seed[s][m, k], rows.y[m, k], groups[m])
                pooled, within = column_aurocs(*args)
                b_pooled, b_within = column_aurocs(*args, weights=mult[:, rows.scene[m]])
                for metric, value, replicates in (
                    ("auroc", pooled, b_pooled),
                    ("auroc_within_class", within, b_within),
                ):
                    cell = point.setdefault(model, {}).setdefault(var, {})
                    cell.setdefault(metric, []).append(float(value[0]))
                    rep = reps.setdefault(model, {}).setdefault(var, {})
                    rep.setdefault(metric, []).append(replicates)
        for var, k in REAL_VARIABILITIES:
            coverage.setdefault(var, []).append(_coverage(rows, k, groups))
    base = list(scores)[-1]
    diffs = {
        f"{m} - {base}": _differences(point[m], point[base], reps[m], reps[base], bootstrap.level)
        for m in list(scores)[:-1]
    }
    return (
        _row_cells(point, reps, bootstrap.level),
        diffs,
        {var: _mean_coverage(c) for var, c in coverage.items()},
    )


def _row_cells(point: Any, reps: Any, level: float) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for model, per_var in point.items():
        out[model] = {}
        for var, per_metric in per_var.items():
            out[model][var] = {}
            for metric, values in per_metric.items():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    seed_mean = np.nanmean(np.vstack(reps[model][var][metric]), axis=0)
                lo, hi, _ = _percentile(seed_mean, level)
                out[model][var][metric] = summarize(values) | {"low": lo, "high": hi}
    return out


def _differences(
    point_a: Any, point_b: Any, reps_a: Any, reps_b: Any, level: float
) -> dict[str, Any]:
    """Per variability and metric: the seed-mean difference a - b and the percentile interval
    of its replicates (the same multiplicities for both: paired)."""
    out: dict[str, Any] = {}
    for var, _k in REAL_VARIABILITIES:
        out[var] = {}
        for metric in METRICS:
            pa, pb = np.array(point_a[var][metric]), np.array(point_b[var][metric])
            diff = np.vstack(reps_a[var][metric]) - np.vstack(reps_b[var][metric])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                rep = np.nanmean(diff, axis=0)  # the seed-mean difference per replicate
            lo, hi, n = _percentile(rep, level)
            d = float(np.mean(pa - pb))
            out[var][metric] = {
                "diff": d if math.isfinite(d) else None,
                "per_seed": [float(x) for x in pa - pb],
                "low": lo,
                "high": hi,
                "replicates": n,
                "replicate_mean": float(np.mean(rep[np.isfinite(rep)])) if n else None,
                "excludes_zero": bool(lo is not None and hi is not None and (lo > 0 or hi < 0)),
            }
    return out


def _mean_coverage(per_seed: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The coverage figures, the fold-dependent ones averaged over the seeds."""
    first = dict(per_seed[0])
    for key in ("class_fold_groups_with_both_outcomes", "entry_share_of_those_groups"):
        first[key] = float(np.mean([c[key] for c in per_seed]))
    return first


def write_real(out: Path, result: dict[str, Any]) -> dict[str, Any]:
    """Add the Markdown to the results document and write ``real.json`` and ``real.md``."""
    markdown = real_markdown(result)
    result["markdown"] = markdown
    atomic_write_json(out / "real.json", strict_json(result))
    atomic_write_text(out / "real.md", markdown)
    return result


def _cell(c: Mapping[str, Any]) -> str:
    if c.get("mean") is None:
        return "-"
    text = f"{c['mean']:.3f}" + (f" ± {c['std']:.3f}" if c["n"] > 1 else "")
    if c.get("low") is not None:
        text += f" [{c['low']:.3f}, {c['high']:.3f}]"
    return text


def _diff_cell(c: Mapping[str, Any]) -> str:
    if c.get("diff") is None or c.get("low") is None:
        return "-"
    star = " *" if c["excludes_zero"] else ""
    return f"{c['diff']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]{star}"


def real_markdown(result: Mapping[str, Any]) -> str:
    counts = result["data"]["counts"]
    plan, iv = result["plan"], result["interval"]
    head = ["row"] + [
        f"{v} {m}" for v, _ in REAL_VARIABILITIES for m in ("AUROC", "within-class AUROC")
    ]
    body = [
        [
            model,
            *(_cell(result["rows"][model][v][m]) for v, _ in REAL_VARIABILITIES for m in METRICS),
        ]
        for model in result["rows"]
    ]
    for label, per_var in result["differences"].items():
        body.append(
            [label, *(_diff_cell(per_var[v][m]) for v, _ in REAL_VARIABILITIES for m in METRICS)]
        )
    cov = result["within_class"]["coverage"]
    parts = [
        "### Classes and relations only: DeltaVSG and the class prior "
        + (
            "on the public 3RScan / 3DSSG metadata"
            if result["data"]["source"].startswith("public")
            else "on a 3RScan-format folder's validation references"
        ),
        "",
        f"Data: {result['data']['source']}. {counts['references']} references, {counts['pairs']} "
        f"reference -> rescan pairs, {counts['objects']} non-structural objects; "
        f"{counts['position']['entries']} position entries ({counts['position']['positives']} "
        f"moved), {counts['instance']['entries']} instance entries "
        f"({counts['instance']['positives']} removed). Classes and relations only (no geometry "
        "is public; none is used); state changes are not in 3RScan.json.",
        "",
        f"Scene-grouped {plan['folds']}-fold cross-validation over references, seeds "
        f"{plan['seeds']} (each deals its own folds); DeltaVSG early-stopped and calibrated on "
        "an inner validation split of the training folds, the class prior fitted on the "
        "training folds; held-out folds scored once. Mean ± std over the seeds "
        f"[{iv['level']:.0%} {iv['method']} bootstrap interval over {iv['clusters']} "
        f"references, {iv['replicates']} replicates, paired]; within-class AUROC inside "
        "(class, fold) groups, weighted by entries; * the interval excludes zero."
        + (" `--quick` budget: not evidence." if plan["quick"] else ""),
        "",
        md_table(head, body),
        "",
        "Within-class coverage: "
        + "; ".join(
            f"{v}: {c['classes_with_both_outcomes']} of {c['classes']} classes show both "
            f"outcomes ({c['entry_share_of_those_classes']:.0%} of the entries)"
            for v, c in cov.items()
        )
        + ".",
        "",
        f"Command: `{result['command']}`; {result['seconds']:.0f} s.",
    ]
    return "\n".join(parts) + "\n"
