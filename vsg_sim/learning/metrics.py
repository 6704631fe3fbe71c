"""Metrics of per-object change predictions, per variability and overall.

All metrics use only the DEFINED labels (mask 1). For each variability v (columns ``state,
position, instance``):

* ``accuracy``, ``precision``, ``recall``, ``f1`` at threshold 0.5 and at a threshold chosen on
  the validation split (the one maximising validation F1; stored in the checkpoint);
* ``auroc`` (Mann-Whitney statistic with ties counted half, pooled over all objects of all
  pairs), ``auroc_within`` (the mean over scan pairs of the AUROC within each pair, where the
  pair has both classes: the ranking a planner uses inside one scene), ``auroc_within_class``
  (pairs formed only inside an object class, the class AUROCs averaged weighted by entries
  over the classes that show both outcomes: what context adds beyond the class rates; needs
  per-row classes), ``auprc`` (average precision,
  the step-wise area under the precision-recall curve), ``brier`` (mean squared error of the
  probability), ``ece`` (expected calibration error over 10 equal-width probability bins,
  weighted by bin size), ``positives`` and ``count``.

**Overall** (the paper's "overall accuracy / recall", whose aggregation the published code does
not define) is written down here as MICRO aggregation over all defined (object, variability)
entries pooled across the three variabilities: ``overall_accuracy = correct entries / defined
entries`` and ``overall_recall = true positives / positive entries``, at threshold 0.5 (and at
the per-variability validation thresholds). The macro means over the three variabilities are
reported beside them (``macro_*``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.learning.concordance import concordance, rank_index, within_class_auroc
from vsg_sim.learning.embedding import VARIABILITIES

FloatArray = NDArray[np.float64]


class EvaluationError(ValueError):
    """Predictions and labels do not fit together."""


# ---------------------------------------------------------------------------------------------
# Binary metrics (1-D arrays of defined entries)
# ---------------------------------------------------------------------------------------------
def confusion(y: np.ndarray, p: np.ndarray, threshold: float = 0.5) -> tuple[int, int, int, int]:
    """(tp, fp, tn, fn) of predictions ``p >= threshold`` against boolean ``y``."""
    y = np.asarray(y, dtype=bool)
    pred = np.asarray(p) >= threshold
    tp = int((pred & y).sum())
    fp = int((pred & ~y).sum())
    tn = int((~pred & ~y).sum())
    fn = int((~pred & y).sum())
    return tp, fp, tn, fn


def threshold_metrics(y: np.ndarray, p: np.ndarray, threshold: float = 0.5) -> dict[str, float]:
    """Accuracy, precision, recall and F1 at ``threshold`` (0 where undefined: no predictions
    or no positives)."""
    tp, fp, tn, fn = confusion(y, p, threshold)
    n = tp + fp + tn + fn
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {
        "accuracy": (tp + tn) / n if n else float("nan"),
        "precision": precision,
        "recall": recall,
        "f1": f1,
    }


def auroc(y: np.ndarray, p: np.ndarray) -> float:
    """Area under the ROC curve (NaN if only one class is present)."""
    y = np.asarray(y, dtype=bool)
    p = np.asarray(p, dtype=np.float64)
    npos, nneg = int(y.sum()), int((~y).sum())
    if npos == 0 or nneg == 0:
        return float("nan")
    order = np.argsort(p, kind="mergesort")
    ps = p[order]
    ranks = np.empty(len(p))
    # average ranks over ties
    _, start, counts = np.unique(ps, return_index=True, return_counts=True)
    avg = start + (counts + 1) / 2.0
    ranks[order] = np.repeat(avg, counts)
    return float((ranks[y].sum() - npos * (npos + 1) / 2.0) / (npos * nneg))


def auprc(y: np.ndarray, p: np.ndarray) -> float:
    """Average precision: sum over thresholds of (R_k - R_{k-1}) P_k (NaN without positives)."""
    y = np.asarray(y, dtype=bool)
    p = np.asarray(p, dtype=np.float64)
    npos = int(y.sum())
    if npos == 0:
        return float("nan")
    order = np.argsort(-p, kind="mergesort")
    ys, ps = y[order], p[order]
    tp = np.cumsum(ys)
    fp = np.cumsum(~ys)
    last = np.r_[np.nonzero(np.diff(ps))[0], len(ps) - 1]  # one point per distinct threshold
    tp, fp = tp[last], fp[last]
    precision = tp / (tp + fp)
    recall = tp / npos
    return float(np.sum(np.diff(np.r_[0.0, recall]) * precision))


def brier(y: np.ndarray, p: np.ndarray) -> float:
    y = np.asarray(y, dtype=np.float64)
    return float(np.mean((np.asarray(p, dtype=np.float64) - y) ** 2)) if len(y) else float("nan")


def ece(y: np.ndarray, p: np.ndarray, bins: int = 10) -> float:
    """Expected calibration error: sum_b (n_b / n) |mean(y_b) - mean(p_b)|, equal-width bins."""
    y = np.asarray(y, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    if not len(y):
        return float("nan")
    idx = np.minimum((p * bins).astype(np.int64), bins - 1)
    total = 0.0
    for b in range(bins):
        sel = idx == b
        if sel.any():
            total += sel.sum() / len(y) * abs(y[sel].mean() - p[sel].mean())
    return float(total)


def reliability_curve(
    y: np.ndarray, p: np.ndarray, bins: int = 10
) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
    """(mean predicted, observed rate, count) per equal-width bin (NaN for empty bins)."""
    y = np.asarray(y, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    idx = np.minimum((p * bins).astype(np.int64), bins - 1)
    count = np.bincount(idx, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mp = np.bincount(idx, weights=p, minlength=bins) / count
        rate = np.bincount(idx, weights=y, minlength=bins) / count
    return mp, rate, count


def best_f1_threshold(y: np.ndarray, p: np.ndarray) -> float:
    """The threshold among the distinct predicted values that maximises F1 (0.5 if no
    positives). Ties go to the highest threshold."""
    y = np.asarray(y, dtype=bool)
    p = np.asarray(p, dtype=np.float64)
    npos = int(y.sum())
    if npos == 0 or not len(p):
        return 0.5
    order = np.argsort(-p, kind="mergesort")
    ys, ps = y[order], p[order]
    tp = np.cumsum(ys)
    k = np.arange(1, len(ps) + 1)
    last = np.r_[np.nonzero(np.diff(ps))[0], len(ps) - 1]
    f1 = 2 * tp[last] / (k[last] + npos)
    return float(ps[last[int(np.argmax(f1))]])


def binary_report(y: np.ndarray, p: np.ndarray, threshold: float | None = None) -> dict[str, float]:
    """All metrics of one variability (see the module docstring)."""
    y = np.asarray(y, dtype=bool)
    p = np.asarray(p, dtype=np.float64)
    out: dict[str, float] = {"count": len(y), "positives": int(y.sum())}
    out.update(threshold_metrics(y, p, 0.5))
    if threshold is not None:
        out["threshold"] = float(threshold)
        out.update({f"{k}@thr": v for k, v in threshold_metrics(y, p, threshold).items()})
    out.update({"auroc": auroc(y, p), "auprc": auprc(y, p), "brier": brier(y, p), "ece": ece(y, p)})
    return out


# ---------------------------------------------------------------------------------------------
# Per-variability and overall reports
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Predictions:
    """Stacked predictions of many graphs: (M, 3) probabilities, labels and masks, and
    optionally ``graph`` (M,) the index of the graph (scan pair) each row belongs to and
    ``classes`` (M,) the object's full-taxonomy class id."""

    prob: FloatArray
    y: NDArray[np.bool_]
    mask: NDArray[np.bool_]
    graph: NDArray[np.int64] | None = None
    classes: NDArray[np.int64] | None = None

    def __post_init__(self) -> None:
        if not (self.prob.shape == self.y.shape == self.mask.shape) or self.prob.ndim != 2:
            raise EvaluationError(
                f"shapes differ: prob {self.prob.shape}, y {self.y.shape}, mask {self.mask.shape}"
            )
        for name in ("graph", "classes"):
            a = getattr(self, name)
            if a is not None and a.shape != (self.prob.shape[0],):
                raise EvaluationError(f"{name} has shape {a.shape}, expected ({len(self.prob)},)")

    def column(self, k: int) -> tuple[NDArray[np.bool_], FloatArray]:
        m = self.mask[:, k]
        return self.y[m, k], self.prob[m, k]

    def within_graph_auroc(self, k: int) -> float:
        """Mean over graphs (with both classes defined) of the AUROC WITHIN each graph: how
        well objects are ranked inside one scene, which is what a planner uses. Scene-level
        effects that no single scan reveals cancel out of it. NaN without ``graph``."""
        if self.graph is None:
            return float("nan")
        m = self.mask[:, k]
        y, p, g = self.y[m, k], self.prob[m, k], self.graph[m]
        vals = []
        for gid in np.unique(g):
            sel = g == gid
            if 0 < y[sel].sum() < sel.sum():
                vals.append(auroc(y[sel], p[sel]))
        return float(np.mean(vals)) if vals else float("nan")

    def within_class_auroc(self, k: int) -> float:
        """AUROC with pairs formed only inside a class, the class AUROCs averaged weighted by
        their entries over the classes with both outcomes (NaN without ``classes``)."""
        if self.classes is None:
            return float("nan")
        m = self.mask[:, k]
        y = self.y[m, k].astype(np.float64)[None, :]
        u, p, q = concordance(rank_index(self.prob[m, k], self.classes[m]), y, 1.0 - y)
        return float(within_class_auroc(u, p, q)[0])


def report(preds: Predictions, thresholds: Sequence[float] | None = None) -> dict[str, Any]:
    """Per-variability metrics plus the overall micro aggregation (module docstring)."""
    out: dict[str, Any] = {}
    correct = total = tp = pos = 0
    correct_t = tp_t = 0
    for k, name in enumerate(VARIABILITIES):
        y, p = preds.column(k)
        thr = None if thresholds is None else float(thresholds[k])
        out[name] = binary_report(y, p, thr)
        out[name]["auroc_within"] = preds.within_graph_auroc(k)
        out[name]["auroc_within_class"] = preds.within_class_auroc(k)
        pred = p >= 0.5
        correct += int((pred == y).sum())
        total += len(y)
        tp += int((pred & y).sum())
        pos += int(y.sum())
        if thr is not None:
            pred_t = p >= thr
            correct_t += int((pred_t == y).sum())
            tp_t += int((pred_t & y).sum())
    overall: dict[str, float] = {
        "accuracy": correct / total if total else float("nan"),
        "recall": tp / pos if pos else float("nan"),
        "count": total,
        "positives": pos,
    }
    if thresholds is not None:
        overall["accuracy@thr"] = correct_t / total if total else float("nan")
        overall["recall@thr"] = tp_t / pos if pos else float("nan")
    for key in ("accuracy", "f1", "auroc", "auprc", "brier", "ece"):
        vals = [out[v][key] for v in VARIABILITIES if np.isfinite(out[v][key])]
        overall[f"macro_{key}"] = float(np.mean(vals)) if vals else float("nan")
    out["overall"] = overall
    return out


def mean_auroc(preds: Predictions) -> float:
    """Mean AUROC over the variabilities that have both classes (NaN if none)."""
    vals = [auroc(*preds.column(k)) for k in range(len(VARIABILITIES))]
    vals = [v for v in vals if np.isfinite(v)]
    return float(np.mean(vals)) if vals else float("nan")


def choose_thresholds(preds: Predictions) -> tuple[float, float, float]:
    """Per-variability thresholds maximising F1 (use on VALIDATION predictions)."""
    t = [best_f1_threshold(*preds.column(k)) for k in range(len(VARIABILITIES))]
    return (t[0], t[1], t[2])


def gap(model_report: Mapping[str, Any], oracle_report: Mapping[str, Any]) -> dict[str, Any]:
    """``oracle - model`` for AUROC, AUPRC, F1 and Brier, per variability."""
    out: dict[str, Any] = {}
    for v in VARIABILITIES:
        out[v] = {
            k: float(oracle_report[v][k] - model_report[v][k])
            for k in ("auroc", "auprc", "f1", "brier")
        }
    return out


def format_report(rep: Mapping[str, Any], title: str = "") -> str:
    """A compact text table of a :func:`report`."""
    cols = (
        "accuracy",
        "precision",
        "recall",
        "f1",
        "f1@thr",
        "auroc",
        "auroc_within",
        "auprc",
        "brier",
        "ece",
    )
    lines = [title] if title else []
    lines.append(f"{'':10s}" + "".join(f"{c[:10]:>11s}" for c in (*cols, "n")))
    for v in VARIABILITIES:
        r = rep[v]
        lines.append(
            f"{v:10s}"
            + "".join(f"{r.get(c, float('nan')):11.3f}" for c in cols)
            + f"{int(r['count']):11d}"
        )
    o = rep["overall"]
    lines.append(
        f"overall (micro over defined entries): accuracy {o['accuracy']:.3f}, "
        f"recall {o['recall']:.3f}; macro AUROC {o['macro_auroc']:.3f}"
    )
    return "\n".join(lines)
