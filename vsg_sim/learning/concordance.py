r"""Weighted AUROC for many label sets at once: pooled and within classes.

The AUROC of scores :math:`s` against labels is the share of (positive, negative) pairs that the
scores order correctly, ties counted half (the Mann-Whitney statistic). With entry weights
:math:`w^+_i` (how much entry :math:`i` counts as a positive) and :math:`w^-_j` (as a
negative),

.. math::
    \mathrm{AUC} = \frac{\sum_{i,j} w^+_i w^-_j \big([s_i > s_j] + \tfrac12 [s_i = s_j]\big)}
                        {\sum_i w^+_i \sum_j w^-_j}.

Realised labels are ``w+ = y, w- = 1 - y``; a scene bootstrap multiplies both by the
multiplicity of the entry's scene; a Monte Carlo draw of outcomes uses the drawn labels. One
call scores R such weightings (rows) together: the entries are sorted once into tie groups
(:func:`rank_index`), and every row needs only its per-group sums (a sparse product) and a
cumulative sum, O(R (N + G)).

Within classes, pairs are only formed inside a class: the groups are sorted by (class, score)
and the cumulative sums restart at every class. :func:`within_class_auroc` averages the class
AUROCs :math:`U_c / (P_c Q_c)` over the classes that are included and have both outcomes in
the row, weighted by the class's (weighted) number of entries :math:`P_c + Q_c`
(``weighting="entries"``, the default) or by its number of comparable pairs :math:`P_c Q_c`
(``weighting="pairs"``: then the average is :math:`\sum_c U_c / \sum_c P_c Q_c`, the share of
all same-class (positive, negative) pairs ordered correctly). docs/learning.md discusses the
choice.

``diagonal`` (per row and class, :math:`D_c = \sum_{i \in c} w^+_i w^-_i`) removes the pairs of
an entry with itself: a bootstrap copy of an entry that draws its own outcome would otherwise
form tied (positive, negative) pairs with the other copies of the same entry, which the
original set, with one outcome per entry, never has (:func:`self_pairs`).

Scores closer than :data:`TIE_TOLERANCE` (chained along the sorted scores) are one tie: the
float32 probabilities of a model differ in their last bit between batches (a class prior's
rates do), which must not break ties.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Scores closer than this (absolute; probabilities) are tied.
TIE_TOLERANCE = 1e-7


@dataclass(frozen=True)
class RankIndex:
    """Tie groups of one score vector, sorted by (class, score).

    Attributes:
        onehot: (N, G) sparse matrix, entry -> its tie group.
        group_class: (G,) class segment of every group (all 0 when pooled).
        class_start: (C,) index of the first group of every class segment.
        classes: (C,) the class label of every segment (``[0]`` when pooled).
    """

    onehot: sp.csr_matrix
    group_class: IntArray
    class_start: IntArray
    classes: IntArray

    @property
    def num_entries(self) -> int:
        return int(self.onehot.shape[0])

    @property
    def num_classes(self) -> int:
        return len(self.classes)


def rank_index(scores: np.ndarray, classes: np.ndarray | None = None) -> RankIndex:
    """The :class:`RankIndex` of ``scores`` (N,), within ``classes`` (N,) when given."""
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    n = len(s)
    c = np.zeros(n, dtype=np.int64) if classes is None else np.asarray(classes, dtype=np.int64)
    if c.shape != (n,):
        raise ValueError(f"classes has shape {c.shape}, expected ({n},)")
    if n and not np.isfinite(s).all():
        raise ValueError("scores must be finite")
    order = np.lexsort((s, c))
    cs, ss = c[order], s[order]
    new_group = np.ones(n, dtype=bool)
    if n > 1:
        new_group[1:] = (cs[1:] != cs[:-1]) | (ss[1:] - ss[:-1] > TIE_TOLERANCE)
    group_sorted = np.cumsum(new_group) - 1
    group = np.empty(n, dtype=np.int64)
    group[order] = group_sorted
    num_groups = int(group_sorted[-1]) + 1 if n else 0
    starts = np.flatnonzero(new_group)
    group_cls_raw = cs[starts]
    new_class = np.ones(num_groups, dtype=bool)
    if num_groups > 1:
        new_class[1:] = group_cls_raw[1:] != group_cls_raw[:-1]
    group_class = np.cumsum(new_class) - 1
    class_start = np.flatnonzero(new_class).astype(np.int64)
    onehot = sp.csr_matrix(
        (np.ones(n), (np.arange(n), group)), shape=(n, max(num_groups, 1)), dtype=np.float64
    )
    return RankIndex(onehot, group_class.astype(np.int64), class_start, group_cls_raw[class_start])


def concordance(
    index: RankIndex, pos: np.ndarray, neg: np.ndarray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per row and class: concordant weight, positive weight and negative weight.

    Args:
        index: from :func:`rank_index` of the N entries.
        pos, neg: (R, N) weights of every entry as a positive / as a negative.

    Returns:
        (U, P, Q), each (R, C): ``U / (P Q)`` is the AUROC of class segment ``c`` in row ``r``.
    """
    pos = np.atleast_2d(np.asarray(pos, dtype=np.float64))
    neg = np.atleast_2d(np.asarray(neg, dtype=np.float64))
    if pos.shape != neg.shape or pos.shape[1] != index.num_entries:
        raise ValueError(
            f"weights have shapes {pos.shape} / {neg.shape}, expected (R, {index.num_entries})"
        )
    rows = pos.shape[0]
    if index.num_entries == 0:
        z = np.zeros((rows, index.num_classes))
        return z, z, z
    pg = np.asarray((index.onehot.T @ pos.T).T)  # (R, G)
    ng = np.asarray((index.onehot.T @ neg.T).T)
    below = np.cumsum(ng, axis=1) - ng  # negative weight strictly below, over all groups
    below -= below[:, index.class_start][:, index.group_class]  # ... restarted per class
    u = pg * (below + 0.5 * ng)
    starts = index.class_start
    return (
        np.add.reduceat(u, starts, axis=1),
        np.add.reduceat(pg, starts, axis=1),
        np.add.reduceat(ng, starts, axis=1),
    )


#: Class weightings of :func:`within_class_auroc`.
WEIGHTINGS: tuple[str, ...] = ("entries", "pairs")


def self_pairs(index: RankIndex, pos: np.ndarray, neg: np.ndarray) -> FloatArray:
    """(R, C) per row and class segment: ``sum_i pos_i neg_i``, the (positive, negative) pairs
    that an entry forms with itself (copies of one entry with different outcomes)."""
    pos = np.atleast_2d(np.asarray(pos, dtype=np.float64))
    neg = np.atleast_2d(np.asarray(neg, dtype=np.float64))
    if index.num_entries == 0:
        return np.zeros((pos.shape[0], index.num_classes))
    g = index.onehot.shape[1]
    to_class = sp.csr_matrix(
        (np.ones(g), (np.arange(g), index.group_class)), shape=(g, index.num_classes)
    )
    seg = sp.csr_matrix(index.onehot @ to_class)
    return np.asarray((seg.T @ (pos * neg).T).T)


def _ratio(u: FloatArray, den: FloatArray, ok: np.ndarray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(ok, u / np.where(ok, den, 1.0), 0.0)


def pooled_auroc(
    u: FloatArray, p: FloatArray, q: FloatArray, diagonal: FloatArray | None = None
) -> FloatArray:
    """(R,) AUROC of a pooled (one-class) :func:`concordance`; NaN where a row lacks an outcome
    (``diagonal``: the self-pairs to leave out, module docstring)."""
    d = np.zeros_like(p[:, 0]) if diagonal is None else diagonal[:, 0]
    den = p[:, 0] * q[:, 0] - d
    ok = den > 1e-12
    return np.where(ok, _ratio(u[:, 0] - 0.5 * d, den, ok), np.nan)


def within_class_auroc(
    u: FloatArray,
    p: FloatArray,
    q: FloatArray,
    include: np.ndarray | None = None,
    weighting: str = "entries",
    diagonal: FloatArray | None = None,
) -> FloatArray:
    """(R,) mean class AUROC over the classes in ``include`` ((C,) or per row (R, C) bool; all
    when None) that have both outcomes in the row, weighted by each class's entries ``p + q``
    (``weighting="entries"``) or its comparable pairs ``p q`` (``"pairs"``); NaN if none.
    ``diagonal``: the self-pairs to leave out (module docstring)."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    d = np.zeros_like(p) if diagonal is None else diagonal
    den = p * q - d
    ok = den > 1e-12
    if include is not None:
        inc = np.asarray(include, dtype=bool)
        ok &= inc[None, :] if inc.ndim == 1 else inc
    auc = _ratio(u - 0.5 * d, den, ok)
    w = np.where(ok, p + q if weighting == "entries" else den, 0.0)
    total = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, (auc * w).sum(axis=1) / np.where(total > 0, total, 1.0), np.nan)
