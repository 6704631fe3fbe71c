"""The batched, weighted AUROC against the plain Mann-Whitney AUROC of vsg_sim.learning.metrics."""

from __future__ import annotations

import numpy as np
import pytest

from vsg_sim.learning.concordance import (
    concordance,
    pooled_auroc,
    rank_index,
    within_class_auroc,
)
from vsg_sim.learning.metrics import auroc


def _data(seed: int = 0, n: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    scores = np.round(rng.random(n), 2)  # many ties
    y = rng.random(n) < 0.3
    classes = rng.integers(0, 6, n) * 7 + 3  # arbitrary, non-contiguous labels
    return scores, y, classes


def test_pooled_matches_mann_whitney() -> None:
    s, y, _ = _data()
    w = y.astype(float)[None]
    assert pooled_auroc(*concordance(rank_index(s), w, 1 - w))[0] == pytest.approx(auroc(y, s))


def test_weights_equal_replicated_entries() -> None:
    s, y, _ = _data(1)
    m = np.random.default_rng(5).integers(0, 4, len(s)).astype(float)
    rep = np.repeat(np.arange(len(s)), m.astype(int))
    got = pooled_auroc(*concordance(rank_index(s), (m * y)[None], (m * ~y)[None]))[0]
    assert got == pytest.approx(auroc(y[rep], s[rep]))


def test_rows_are_independent_label_sets() -> None:
    s, _, _ = _data(2)
    labels = np.random.default_rng(3).random((4, len(s))) < 0.4
    got = pooled_auroc(*concordance(rank_index(s), labels * 1.0, ~labels * 1.0))
    np.testing.assert_allclose(got, [auroc(row, s) for row in labels])


def test_within_class_is_the_entry_weighted_mean_of_class_aurocs() -> None:
    s, y, c = _data(4)
    w = y.astype(float)[None]
    got = within_class_auroc(*concordance(rank_index(s, c), w, 1 - w))[0]
    parts = [(auroc(y[c == k], s[c == k]), (c == k).sum()) for k in np.unique(c)]
    parts = [(a, n) for a, n in parts if np.isfinite(a)]
    assert got == pytest.approx(sum(a * n for a, n in parts) / sum(n for _, n in parts))
    # an included class set drops the others
    idx = rank_index(s, c)
    include = idx.classes == idx.classes[0]
    first = within_class_auroc(*concordance(idx, w, 1 - w), include=include)[0]
    k = idx.classes[0]
    assert first == pytest.approx(auroc(y[c == k], s[c == k]))


def test_constant_within_class_scores_give_one_half() -> None:
    _, y, c = _data(6)
    # a class prior: one value per class, with last-bit noise as float32 batches produce
    s = (c / 100.0) + np.random.default_rng(0).choice([0.0, 1e-9], len(c))
    w = y.astype(float)[None]
    assert within_class_auroc(*concordance(rank_index(s, c), w, 1 - w))[0] == 0.5


def test_undefined_rows_are_nan_and_bad_shapes_raise() -> None:
    s = np.array([0.1, 0.2, 0.3])
    pos = np.array([[1.0, 1.0, 1.0]])
    assert np.isnan(pooled_auroc(*concordance(rank_index(s), pos, 1 - pos))[0])
    with pytest.raises(ValueError, match="expected"):
        concordance(rank_index(s), np.ones((1, 2)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="finite"):
        rank_index(np.array([0.1, np.nan]))
