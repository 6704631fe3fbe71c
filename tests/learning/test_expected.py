"""Expected metrics against exact enumeration, and the paired scene bootstrap."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vsg_sim.learning.expected import (
    ExpectedConfig,
    TruthRows,
    bootstrap_replicates,
    both_outcomes_probability,
    expected_report,
)
from vsg_sim.learning.expected_section import expected_section
from vsg_sim.learning.metrics import auroc
from vsg_sim.stats import difference_interval


def _rows(p: np.ndarray, classes: np.ndarray, scenes: np.ndarray | None = None) -> TruthRows:
    n = len(p)
    scenes = np.zeros(n, dtype=np.int64) if scenes is None else scenes
    return TruthRows(
        p_true=np.repeat(p[:, None], 3, axis=1),
        y=np.repeat((p > 0.5)[:, None], 3, axis=1),
        mask=np.ones((n, 3), dtype=bool),
        classes=classes.astype(np.int64),
        scenes=scenes.astype(np.int64),
        scene_ids=tuple(f"s{k}" for k in range(int(scenes.max()) + 1)),
    )


def _exact_expected_auroc(p: np.ndarray, s: np.ndarray) -> float:
    """E[AUC | both outcomes occur] by enumerating every outcome."""
    num = den = 0.0
    for bits in itertools.product([False, True], repeat=len(p)):
        y = np.array(bits)
        if y.all() or not y.any():
            continue
        prob = float(np.prod(np.where(y, p, 1 - p)))
        num += prob * auroc(y, s)
        den += prob
    return num / den


def test_monte_carlo_auroc_matches_enumeration() -> None:
    p = np.array([0.1, 0.5, 0.8, 0.3, 0.6, 0.2, 0.9])
    s = np.array([0.2, 0.4, 0.4, 0.1, 0.7, 0.3, 0.5])  # a tie, an imperfect ranking
    rows = _rows(p, np.zeros(7))
    rep = expected_report(np.repeat(s[:, None], 3, axis=1), rows, ExpectedConfig(draws=20000))
    exact = _exact_expected_auroc(p, s)
    got = rep["position"]
    assert abs(got["auroc"] - exact) < 4 * got["auroc_se"] + 1e-9
    assert got["auroc_se"] < 0.003


def test_exact_log_loss_brier_and_oracle_floor() -> None:
    rng = np.random.default_rng(0)
    p = rng.random(200) * 0.6
    rows = _rows(p, rng.integers(0, 4, 200))
    q = np.clip(p + rng.normal(0, 0.1, 200), 0.01, 0.99)
    model = expected_report(np.repeat(q[:, None], 3, axis=1), rows, ExpectedConfig(draws=50))
    oracle = expected_report(rows.p_true, rows, ExpectedConfig(draws=50))
    for v in ("state", "position", "instance"):
        assert model[v]["brier"] == pytest.approx(np.mean((q - p) ** 2 + p * (1 - p)))
        ll = -np.mean(p * np.log(q) + (1 - p) * np.log(1 - q))
        assert model[v]["log_loss"] == pytest.approx(ll)
        assert oracle[v]["brier"] == pytest.approx(np.mean(p * (1 - p)))
        assert (
            oracle[v]["brier"] < model[v]["brier"] and oracle[v]["log_loss"] < model[v]["log_loss"]
        )


def test_within_class_prior_is_one_half_and_oracle_ranks_inside_classes() -> None:
    rng = np.random.default_rng(1)
    classes = rng.integers(0, 5, 600)
    base = np.array([0.05, 0.2, 0.4, 0.6, 0.0])[classes]
    context = rng.lognormal(0, 0.6, 600)
    p = np.minimum(0.95, base * context)
    rows = _rows(p, classes)
    cfg = ExpectedConfig(draws=400)
    prior = expected_report(np.repeat(base[:, None], 3, axis=1), rows, cfg)
    oracle = expected_report(rows.p_true, rows, cfg)
    for v in ("state", "position", "instance"):
        assert prior[v]["auroc_within_class"] == 0.5
        assert oracle[v]["auroc_within_class"] > 0.6
        # class 4 never changes: left out
        assert prior[v]["classes_within"] == 4
        assert oracle[v]["auroc"] > prior[v]["auroc"]


def test_both_outcomes_probability_is_exact() -> None:
    p = np.array([0.1, 0.5, 0.0, 1.0, 0.3])
    c = np.array([0, 0, 1, 1, 2])
    got = both_outcomes_probability(p, c)
    assert got[0] == pytest.approx(1 - 0.9 * 0.5 - 0.1 * 0.5)
    assert got[1] == pytest.approx(1.0)  # one surely negative, one surely positive
    assert got[2] == pytest.approx(0.0)  # a single entry never shows both


def test_paired_bootstrap_is_seeded_and_excludes_zero_for_a_real_gain() -> None:
    rng = np.random.default_rng(2)
    n, scenes = 900, 30
    classes = rng.integers(0, 6, n)
    base = np.array([0.05, 0.1, 0.2, 0.3, 0.4, 0.5])[classes]
    p = np.minimum(0.95, base * rng.lognormal(0, 0.7, n))
    rows = _rows(p, classes, rng.integers(0, scenes, n))
    cfg = ExpectedConfig(draws=200, bootstrap=200, bootstrap_draws=4)
    prior = np.repeat(base[:, None], 3, axis=1)
    a = bootstrap_replicates(rows.p_true, rows, cfg)
    b = bootstrap_replicates(prior, rows, cfg)
    again = bootstrap_replicates(rows.p_true, rows, cfg)
    np.testing.assert_array_equal(a["state"]["expected_auroc"], again["state"]["expected_auroc"])
    d = difference_interval(
        a["position"]["expected_auroc_within_class"],
        b["position"]["expected_auroc_within_class"],
        0.2,
    )
    assert d["low"] > 0.05 and d["replicates"] == 200
    same = difference_interval(b["position"]["auroc"], b["position"]["auroc"], 0.0)
    assert same["low"] == same["high"] == 0.0
    # a list of seeds' replicates is averaged before the difference
    two = difference_interval([a["state"]["auroc"], a["state"]["auroc"]], b["state"]["auroc"], 0.0)
    one = difference_interval(a["state"]["auroc"], b["state"]["auroc"], 0.0)
    assert two["low"] == pytest.approx(one["low"]) and two["high"] == pytest.approx(one["high"])
    section = expected_section(
        {"oracle": rows.p_true, "prior": prior}, rows, cfg, [("oracle", "prior")]
    )
    cell = section["differences"]["oracle - prior"]["instance"]["expected_auroc_within_class"]
    oracle_w = section["reports"]["oracle"]["instance"]["auroc_within_class"]
    assert cell["diff"] == pytest.approx(oracle_w - 0.5)
    with pytest.raises(ValueError, match="unknown score sets"):
        expected_section({"prior": prior}, rows, cfg, [("oracle", "prior")])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"draws": 0},
        {"bootstrap": -1},
        {"min_both": -0.1},
        {"min_both": 1.5},
        {"seed": -2},
        {"draws": 1.5},
    ],
)
def test_config_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="ExpectedConfig"):
        ExpectedConfig(**kwargs)


def test_truth_rows_validation() -> None:
    with pytest.raises(ValueError, match="must all be"):
        TruthRows(
            np.zeros((3, 3)),
            np.zeros((3, 2), bool),
            np.zeros((3, 3), bool),
            np.zeros(3, np.int64),
            np.zeros(3, np.int64),
            ("a",),
        )
    with pytest.raises(ValueError, match="probabilities"):
        _rows(np.array([0.2, math.nan]), np.zeros(2))


def test_bootstrap_without_resampling_reproduces_the_expected_metric(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import vsg_sim.learning.expected as expected

    rng = np.random.default_rng(4)
    n = 600
    classes = rng.integers(0, 5, n)
    p = np.minimum(0.9, np.array([0.05, 0.1, 0.2, 0.3, 0.4])[classes] * rng.lognormal(0, 0.6, n))
    rows = _rows(p, classes, rng.integers(0, 20, n))
    scores = np.repeat((p * rng.lognormal(0, 0.3, n))[:, None], 3, axis=1)
    monkeypatch.setattr(expected, "scene_multiplicities", lambda s, c: np.ones((4, s)))
    cfg = ExpectedConfig(draws=4000, bootstrap=4, bootstrap_draws=1000)
    rep = expected_report(scores, rows, cfg)["position"]
    reps = bootstrap_replicates(scores, rows, cfg)["position"]
    for metric, key in (
        ("expected_auroc", "auroc"),
        ("expected_auroc_within_class", "auroc_within_class"),
    ):
        assert abs(np.mean(reps[metric]) - rep[key]) < 0.006
    np.testing.assert_allclose(reps["auroc"], rep["realised_auroc"])
