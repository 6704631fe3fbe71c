"""Figures of the experiments: PR curves and reliability diagrams, one panel per variability."""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np

from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.metrics import Predictions, reliability_curve


def pr_curve(y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(recall, precision) at every distinct threshold, highest first (for plotting; the area
    is :func:`vsg_sim.learning.evaluation.auprc`)."""
    y = np.asarray(y, dtype=bool)
    p = np.asarray(p, dtype=np.float64)
    if not y.any():
        return np.zeros(0), np.zeros(0)
    order = np.argsort(-p, kind="mergesort")
    ys, ps = y[order], p[order]
    tp = np.cumsum(ys)
    fp = np.cumsum(~ys)
    last = np.r_[np.nonzero(np.diff(ps))[0], len(ps) - 1]
    return tp[last] / y.sum(), tp[last] / (tp[last] + fp[last])


def figure_png(fig: Any, title: str) -> bytes:
    """A finished Matplotlib figure as PNG bytes (titled, tight layout, 110 dpi); closes it."""
    import matplotlib.pyplot as plt

    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _variability_figure(title: str, draw: Any, xlabel: str, ylabel: str, ylim: float) -> bytes:
    """One panel per variability; ``draw(ax, k)`` fills panel ``k``. Returns PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(VARIABILITIES), figsize=(15, 4.6))
    for k, (ax, var) in enumerate(zip(axes, VARIABILITIES, strict=True)):
        draw(ax, k)
        ax.set_title(var)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, ylim)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return figure_png(fig, title)


def plot_pr_curves(preds: Mapping[str, Predictions], title: str) -> bytes:
    """One PR panel per variability with a curve per model; PNG bytes."""
    from vsg_sim.learning.metrics import auprc

    def draw(ax: Any, k: int) -> None:
        for name, pr in preds.items():
            y, p = pr.column(k)
            r, prec = pr_curve(y, p)
            if len(r):
                ax.step(r, prec, where="pre", label=f"{name} (AP {auprc(y, p):.3f})")

    return _variability_figure(title, draw, "recall", "precision", 1.02)


def plot_reliability(preds: Mapping[str, Predictions], title: str, bins: int = 10) -> bytes:
    """Reliability diagram (observed rate vs mean predicted probability) per variability."""
    from vsg_sim.learning.metrics import ece

    def draw(ax: Any, k: int) -> None:
        ax.plot([0, 1], [0, 1], color="grey", linestyle="--", linewidth=1, label="calibrated")
        for name, pr in preds.items():
            y, p = pr.column(k)
            if not len(y):
                continue
            mp, rate, count = reliability_curve(y, p, bins)
            ok = count > 0
            ax.plot(mp[ok], rate[ok], marker="o", label=f"{name} (ECE {ece(y, p, bins):.3f})")

    return _variability_figure(
        title, draw, "mean predicted probability", "observed change rate", 1.0
    )
