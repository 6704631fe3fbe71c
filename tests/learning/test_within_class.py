"""The within-class AUROC's class weighting and inclusion threshold on hand-built cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from vsg_sim.learning.concordance import concordance, rank_index, within_class_auroc
from vsg_sim.learning.expected import (
    WITHIN_THRESHOLDS,
    WITHIN_WEIGHTING,
    ExpectedConfig,
    TruthRows,
    classes_key,
    expected_report,
    within_key,
)


def _rows(p: np.ndarray, classes: np.ndarray) -> TruthRows:
    n = len(p)
    return TruthRows(
        p_true=np.repeat(p[:, None], 3, axis=1),
        y=np.repeat((p > 0.5)[:, None], 3, axis=1),
        mask=np.ones((n, 3), dtype=bool),
        classes=classes.astype(np.int64),
        scenes=np.zeros(n, dtype=np.int64),
        scene_ids=("s0",),
    )


def _two_classes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Class 0: 1 positive above 1 negative (AUROC 1, 2 entries, 1 pair). Class 1: 5 positives,
    5 negatives, 15 of the 25 pairs in order (AUROC 0.6, 10 entries, 25 pairs)."""
    s = np.array([0.9, 0.1, 0.1, 0.3, 0.5, 0.7, 0.9, 0.0, 0.2, 0.4, 0.6, 0.8])
    y = np.array([1, 0, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0], dtype=bool)
    c = np.array([0, 0] + [1] * 10)
    return s, y, c


def test_entries_and_pairs_weightings_on_realised_labels() -> None:
    s, y, c = _two_classes()
    w = y.astype(float)[None]
    u, p, q = concordance(rank_index(s, c), w, 1 - w)
    entries = (2 * 1.0 + 10 * 0.6) / 12
    pairs = (1 * 1.0 + 25 * 0.6) / 26  # = all concordant same-class pairs / all of them
    assert within_class_auroc(u, p, q)[0] == pytest.approx(entries)
    assert within_class_auroc(u, p, q, weighting="entries")[0] == pytest.approx(entries)
    assert within_class_auroc(u, p, q, weighting="pairs")[0] == pytest.approx(pairs)
    assert within_class_auroc(u, p, q, weighting="pairs")[0] == pytest.approx(16 / 26)
    with pytest.raises(ValueError, match="weighting"):
        within_class_auroc(u, p, q, weighting="classes")
    # outcomes that are certain: every expected value is the realised one
    rep = expected_report(np.repeat(s[:, None], 3, axis=1), _rows(y * 1.0, c))["state"]
    assert rep["auroc_within_class"] == pytest.approx(entries)
    assert rep["realised_auroc_within_class"] == pytest.approx(entries)
    assert rep["realised_auroc_within_class_pairs"] == pytest.approx(pairs)
    for t in WITHIN_THRESHOLDS:
        assert rep[within_key("entries", t)] == pytest.approx(entries)
        assert rep[within_key("pairs", t)] == pytest.approx(pairs)


def _exact(
    probs: dict[str, float], auc: dict[str, float], weight: dict[str, int], t: float
) -> float:
    """E[weighted mean AUROC of the classes that show both outcomes | at least one does],
    over the classes with P(both) >= t; each class shows both with probability P(both)."""
    inc = [k for k in probs if probs[k] >= t]
    num = den = 0.0
    for bits in itertools.product([False, True], repeat=len(inc)):
        pr = float(
            np.prod([probs[k] if b else 1 - probs[k] for k, b in zip(inc, bits, strict=True)])
        )
        on = [k for k, b in zip(inc, bits, strict=True) if b]
        if on:
            num += pr * sum(weight[k] * auc[k] for k in on) / sum(weight[k] for k in on)
            den += pr
    return num / den


def test_inclusion_thresholds_and_weightings_give_their_known_values() -> None:
    # each class: negatives that never change and one entry that changes with probability P,
    # so P(both outcomes) = P and the class AUROC is 1 (changer scored above) or 0 (below)
    p = np.array([0.0, 0.2, 0.0, 0.4, 0.0, 0.9, 0.0, 0.0, 0.0, 0.6])
    s = np.array([0.2, 0.8, 0.5, 0.1, 0.2, 0.8, 0.5, 0.5, 0.5, 0.1])
    c = np.array([0, 0, 1, 1, 2, 2, 3, 3, 3, 3])
    probs = {"a": 0.2, "b": 0.4, "c": 0.9, "d": 0.6}
    auc = {"a": 1.0, "b": 0.0, "c": 1.0, "d": 0.0}
    weights = {
        "entries": {"a": 2, "b": 2, "c": 2, "d": 4},
        "pairs": {"a": 1, "b": 1, "c": 1, "d": 3},
    }
    rep = expected_report(np.repeat(s[:, None], 3, axis=1), _rows(p, c), ExpectedConfig(40000))
    got = rep["position"]
    values = {}
    for w in ("entries", "pairs"):
        for t in WITHIN_THRESHOLDS:
            values[w, t] = _exact(probs, auc, weights[w], t)
            assert got[within_key(w, t)] == pytest.approx(values[w, t], abs=0.01)
    assert got["auroc_within_class"] == pytest.approx(values["entries", 0.0], abs=0.01)
    # the hand-built case separates the variants: 0.1 keeps every class, 0.25 drops a, 0.5 b too
    assert values["entries", 0.1] == values["entries", 0.0]
    for w in ("entries", "pairs"):
        by_t = [values[w, t] for t in (0.1, 0.25, 0.5)]
        assert min(abs(x - y) for x, y in itertools.combinations(by_t, 2)) > 0.02
    for t in WITHIN_THRESHOLDS:
        assert values["entries", t] - values["pairs", t] > 0.03  # d has 4 entries but 3 pairs
    assert values["entries", 0.5] == pytest.approx(0.5625)  # c alone 1, d alone 0, both 2/6
    counts = [got[classes_key(t)] for t in WITHIN_THRESHOLDS]
    assert counts == [4, 4, 3, 2] and got["classes_within"] == 4
    # a threshold in the config moves the default value to that threshold's
    at_half = expected_report(
        np.repeat(s[:, None], 3, axis=1), _rows(p, c), ExpectedConfig(40000, min_both=0.5)
    )["position"]
    assert at_half["auroc_within_class"] == pytest.approx(values["entries", 0.5], abs=0.01)
    assert at_half["classes_within"] == 2


def test_the_default_is_the_expectation_of_the_realised_within_class_auroc() -> None:
    rng = np.random.default_rng(7)
    p = rng.uniform(0.05, 0.7, 10)
    c = np.array([0, 0, 0, 0, 1, 1, 1, 2, 2, 2])
    s = p * rng.lognormal(0, 0.5, 10)
    idx = rank_index(s, c)
    num = den = 0.0
    for bits in itertools.product([0.0, 1.0], repeat=10):
        y = np.array(bits)[None]
        value = within_class_auroc(*concordance(idx, y, 1 - y))[0]
        if np.isfinite(value):
            pr = float(np.prod(np.where(y[0] > 0, p, 1 - p)))
            num, den = num + pr * value, den + pr
    rep = expected_report(np.repeat(s[:, None], 3, axis=1), _rows(p, c), ExpectedConfig(20000))
    got = rep["instance"]
    assert (WITHIN_WEIGHTING, ExpectedConfig().min_both) == ("entries", 0.0)
    assert abs(got["auroc_within_class"] - num / den) < 4 * got["auroc_within_class_se"] + 1e-9
