"""Scene-bootstrap intervals: BCa and percentile on known cases, the range of a bounded
statistic, the recorded method / unit / clusters, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from vsg_sim.learning.concordance import concordance, pooled_auroc, rank_index, self_pairs
from vsg_sim.learning.expected import (
    ExpectedConfig,
    TruthRows,
    bootstrap_replicates,
    expected_report,
    jackknife_values,
    scene_multiplicities,
)
from vsg_sim.learning.expected_section import expected_section
from vsg_sim.stats import bca_levels, difference_interval


def _scene_mean_replicates(x: np.ndarray, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Scene-bootstrap replicates and jackknife values of the mean of per-scene values."""
    mult = scene_multiplicities(len(x), ExpectedConfig(bootstrap=b, seed=3))
    return mult @ x / len(x), (x.sum() - x) / (len(x) - 1)


def test_bca_and_percentile_match_scipy_on_the_mean_of_skewed_scenes() -> None:
    x = np.random.default_rng(0).exponential(1.0, 40)  # skewed: BCa differs from percentile
    reps, jack = _scene_mean_replicates(x, 20000)
    zeros_b, zeros_s = np.zeros_like(reps), np.zeros_like(jack)
    for method in ("BCa", "percentile"):
        ref = stats.bootstrap(
            (x,), np.mean, n_resamples=20000, method=method, random_state=0
        ).confidence_interval
        got = difference_interval(
            reps, zeros_b, float(x.mean()), jackknife=(jack, zeros_s), method=method.lower()
        )
        width = ref.high - ref.low
        assert got["method"] == method
        assert abs(got["low"] - ref.low) < 0.03 * width
        assert abs(got["high"] - ref.high) < 0.03 * width
    bca = difference_interval(reps, zeros_b, float(x.mean()), jackknife=(jack, zeros_s))
    pct = difference_interval(reps, zeros_b, float(x.mean()))
    # right skew: BCa moves both limits up from the percentile ones
    assert bca["method"] == "BCa" and pct["method"] == "percentile"
    assert bca["low"] > pct["low"] and bca["high"] > pct["high"]
    assert bca["acceleration"] > 0


def test_bca_is_the_percentile_interval_without_bias_or_skew() -> None:
    reps = np.linspace(-1.0, 1.0, 2001)  # symmetric about the point, median = point
    jack = np.array([-1.0, 1.0, -2.0, 2.0])  # symmetric: no acceleration
    lo, hi, z0, accel = bca_levels(reps, 0.0, jack)
    assert z0 == pytest.approx(0.0) and accel == pytest.approx(0.0)
    assert (lo, hi) == pytest.approx((0.025, 0.975))
    # a shifted bootstrap distribution (bias) moves the levels: 70% of replicates below
    lo, hi, z0, _ = bca_levels(reps, float(np.quantile(reps, 0.7)), jack)
    assert z0 == pytest.approx(stats.norm.ppf(0.7), abs=1e-3)
    assert lo > 0.025 and hi > 0.975


def _bounded_case() -> tuple[TruthRows, np.ndarray]:
    rng = np.random.default_rng(1)
    n, scenes = 240, 24
    y = rng.random(n) < 0.3
    p = np.where(y, 0.9, 0.05)
    s = np.where(y, 0.8, 0.2) + rng.normal(0, 0.15, n)  # AUROC close to its bound 1
    rows = TruthRows(
        p_true=np.repeat(p[:, None], 3, axis=1),
        y=np.repeat(y[:, None], 3, axis=1),
        mask=np.ones((n, 3), dtype=bool),
        classes=np.zeros(n, dtype=np.int64),
        scenes=rng.integers(0, scenes, n).astype(np.int64),
        scene_ids=tuple(f"s{k}" for k in range(scenes)),
    )
    return rows, np.repeat(s[:, None], 3, axis=1)


def test_percentile_and_bca_stay_in_range_where_basic_does_not() -> None:
    rows, scores = _bounded_case()
    cfg = ExpectedConfig(draws=100, bootstrap=400, bootstrap_draws=2)
    point = expected_report(scores, rows, cfg)["position"]["realised_auroc"]
    reps = bootstrap_replicates(scores, rows, cfg)["position"]["auroc"]
    jack = jackknife_values(scores, rows, cfg)["position"]["auroc"]
    assert 0.99 < point < 1.0
    zeros = (np.zeros_like(reps), np.zeros_like(jack))
    args = (reps, zeros[0], point)
    basic = difference_interval(*args, jackknife=(jack, zeros[1]), method="basic")
    pct = difference_interval(*args, method="percentile")
    bca = difference_interval(*args, jackknife=(jack, zeros[1]))
    assert basic["high"] > 1.0  # the pivot reflects the skew past the bound
    for c in (pct, bca):
        assert 0.0 <= c["low"] <= c["high"] <= 1.0
        assert reps.min() <= c["low"] and c["high"] <= reps.max()


def test_intervals_record_method_unit_clusters_and_are_deterministic() -> None:
    rows, scores = _bounded_case()
    cfg = ExpectedConfig(draws=100, bootstrap=60, bootstrap_draws=2)
    flat = np.repeat(np.full(len(rows), 0.3)[:, None], 3, axis=1)
    named = {"model": scores, "flat": flat}
    one = expected_section(named, rows, cfg, [("model", "flat")])
    two = expected_section(named, rows, cfg, [("model", "flat")])
    assert one["differences"] == two["differences"]
    assert one["interval"] | {"clusters": 24, "replicates": 60} == one["interval"]
    assert one["interval"]["method"] == "BCa" and one["interval"]["unit"] == "scene"
    for cells in one["differences"]["model - flat"].values():
        for c in cells.values():
            assert (c["method"], c["unit"], c["clusters"], c["replicates"]) == (
                "BCa",
                "scene",
                24,
                60,
            )
            assert c["low"] <= c["diff"] <= c["high"]
    other = expected_section(named, rows, ExpectedConfig(draws=100, bootstrap=60, seed=1))
    assert other["differences"] == {}
    a = bootstrap_replicates(scores, rows, cfg)["position"]["expected_auroc"]
    b = bootstrap_replicates(scores, rows, ExpectedConfig(bootstrap=60, seed=1))["position"]
    assert not np.array_equal(a, b["expected_auroc"])
    np.testing.assert_array_equal(
        jackknife_values(scores, rows, cfg)["state"]["expected_auroc_within_class"],
        jackknife_values(scores, rows, cfg)["state"]["expected_auroc_within_class"],
    )


def test_interval_arguments_are_checked() -> None:
    reps = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="method"):
        difference_interval(reps, reps, 0.0, method="studentized")
    with pytest.raises(ValueError, match="jackknife"):
        difference_interval(reps, reps, 0.0, method="bca")
    empty = difference_interval(np.full(3, np.nan), np.zeros(3), 0.1)
    assert np.isnan(empty["low"]) and empty["replicates"] == 0


def test_copies_of_one_entry_are_not_paired_with_each_other() -> None:
    # entry a (score 0.9) has two copies, one positive and one negative; entry b (0.1) one
    # negative copy. Pairs: (a+, a-) a tie of an entry with itself, (a+, b-) concordant.
    idx = rank_index(np.array([0.9, 0.1]))
    pos, neg = np.array([[1.0, 0.0]]), np.array([[1.0, 1.0]])
    u, p, q = concordance(idx, pos, neg)
    assert pooled_auroc(u, p, q)[0] == pytest.approx(0.75)
    assert pooled_auroc(u, p, q, diagonal=self_pairs(idx, pos, neg))[0] == pytest.approx(1.0)
