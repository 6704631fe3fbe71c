"""The benchmark's figures and their scene-clustered, paired bootstrap intervals (hand-built
trials, no env)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vsg_sim.benchmark import metrics as bm
from vsg_sim.benchmark.config import BenchmarkConfig, EpisodeResult
from vsg_sim.benchmark.report import format_benchmark_summary
from vsg_sim.benchmark.summary import summarise
from vsg_sim.stats import ClusterBootstrap, mean_of


def _width(e: bm.Estimate) -> float:
    return e.high - e.low


def _scene_trials(
    scenes: int, per_scene: int, scene_sd: float, seed: int = 0
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(scene id of every trial, Coverage's and a planner's distances): the planner saves
    ``1 + b_scene + e`` metres, ``b_scene ~ N(0, scene_sd)`` shared by the scene's trials."""
    rng = np.random.default_rng(seed)
    ids = np.repeat([f"s{k}" for k in range(scenes)], per_scene)
    saving = 1.0 + np.repeat(rng.normal(0, scene_sd, scenes), per_scene)
    saving += rng.normal(0, 1.0, scenes * per_scene)
    cov = 20.0 + rng.uniform(0, 1, scenes * per_scene)
    return list(ids), cov, cov - saving


def test_clustered_interval_is_wider_when_scenes_are_correlated_and_close_when_not() -> None:
    # random-effects model, 5 trials a scene: sqrt((1 + 1/5) / (2/5)) = 1.73 times the iid
    # width when correlated, 1 when not (0.95-1.05 over four data seeds)
    for scene_sd, lo, hi in ((1.0, 1.45, 2.1), (0.0, 0.85, 1.15)):
        ids, cov, p = _scene_trials(200, 5, scene_sd)
        iid = ClusterBootstrap(range(len(ids)), np.random.default_rng(1))  # a trial per cluster
        scene = ClusterBootstrap(ids, np.random.default_rng(1))
        a = bm.paired_difference(p, cov, iid)
        b = bm.paired_difference(p, cov, scene)
        assert a.value == b.value  # the same figure; only its interval differs
        ratio = _width(b) / _width(a)
        assert lo < ratio < hi, (scene_sd, ratio)
        assert (a.scenes, b.scenes, b.trials) == (1000, 200, 1000)


def test_two_stage_counts_the_within_scene_noise_twice() -> None:
    """Why the figures use cluster-only: without any scene effect the two-stage scheme is
    sqrt(1 + 4/5) = 1.34 times too wide (5 trials a scene), cluster-only is not."""
    ids, cov, p = _scene_trials(200, 5, 0.0)
    iid = bm.paired_difference(p, cov, ClusterBootstrap(range(1000), np.random.default_rng(1)))
    two = ClusterBootstrap(ids, np.random.default_rng(1), scheme="two-stage")
    ratio = _width(bm.paired_difference(p, cov, two)) / _width(iid)
    assert 1.2 < ratio < 1.6, ratio


def test_intervals_are_paired_on_the_same_replicates() -> None:
    ids, cov, p = _scene_trials(20, 5, 1.0)
    boot = ClusterBootstrap(ids, np.random.default_rng(0))
    # a difference of identical columns: zero, with a zero-width interval
    same = bm.paired_difference(p, p.copy(), boot)
    assert (same.value, same.low, same.high) == (0.0, 0.0, 0.0)
    # one figure twice: the same interval (the replicates are drawn once, not per figure)
    assert bm.share_shorter(p, cov, boot)[0] == bm.share_shorter(p.copy(), cov, boot)[0]
    # a planner 1 m longer on every trial: the metres saved shift by exactly 1, bounds too
    a, b = bm.paired_difference(p, cov, boot), bm.paired_difference(p + 1.0, cov, boot)
    assert b.value == pytest.approx(a.value - 1.0)
    assert (b.low, b.high) == pytest.approx((a.low - 1.0, a.high - 1.0))


def test_a_failed_trial_leaves_the_others_on_the_same_scenes() -> None:
    ids, cov, p = _scene_trials(20, 5, 1.0)
    boot = ClusterBootstrap(ids, np.random.default_rng(0))
    q = p.copy()
    q[:5] = np.nan  # scene s0: every trial failed
    e = bm.paired_difference(q, cov, boot)
    assert (e.trials, e.scenes) == (95, 19)
    assert e.value == pytest.approx(np.mean((cov - p)[5:]))


def test_same_seed_same_interval() -> None:
    ids, cov, p = _scene_trials(20, 5, 1.0)
    first = bm.saving_fraction(p, cov, cov - 3.0, ClusterBootstrap(ids, np.random.default_rng(7)))
    again = bm.saving_fraction(p, cov, cov - 3.0, ClusterBootstrap(ids, np.random.default_rng(7)))
    other = bm.saving_fraction(p, cov, cov - 3.0, ClusterBootstrap(ids, np.random.default_rng(8)))
    assert first == again and first != other


def test_one_scene_gives_no_interval() -> None:
    boot = ClusterBootstrap(["a"] * 6, np.random.default_rng(0))
    e = bm.paired_difference(np.arange(6.0), np.arange(6.0) + 2.0, boot)
    assert e.value == 2.0 and np.isnan(e.low) and np.isnan(e.high)
    assert e.as_dict()["ci95"] == [None, None]


def test_bad_options_are_refused() -> None:
    with pytest.raises(ValueError, match="scheme"):
        ClusterBootstrap(["a"], np.random.default_rng(0), scheme="trials")
    with pytest.raises(ValueError, match="replicates"):
        ClusterBootstrap(["a"], np.random.default_rng(0), replicates=0)
    with pytest.raises(ValueError, match="mask"):
        mean_of(np.ones(3), ClusterBootstrap(["a", "b"], np.random.default_rng(0)))


def test_metrics_on_known_numbers() -> None:
    boot = ClusterBootstrap(["a", "a", "b", "b"], np.random.default_rng(0))
    cov = np.array([10.0, 10.0, 10.0, 10.0])
    vsg = np.array([5.0, 20.0, 5.0, np.nan])
    orc = np.array([2.0, 2.0, 2.0, 2.0])
    share, ties = bm.share_shorter(vsg, cov, boot)
    assert share.value == pytest.approx(2 / 3) and share.trials == 3 and ties == 0
    sp = bm.speedups(vsg, cov, boot)
    assert sp["ratio_mean"].value == pytest.approx((2 + 0.5 + 2) / 3)
    assert sp["percent_of_sums"].value == pytest.approx(1 - 30 / 30)
    assert bm.saving_fraction(vsg, cov, orc, boot).value == pytest.approx((5 - 10 + 5) / 24)
    assert bm.saving_fraction(orc, cov, orc, boot).value == pytest.approx(1.0)
    d = bm.saving_fraction_difference(orc, vsg, cov, orc, boot)
    assert d.value == pytest.approx(1.0 - (5 - 10 + 5) / 24)


def _results(scenes: int = 6, pairs_per_scene: int = 2) -> list[EpisodeResult]:
    """Hand-built episodes: coverage, vsg, oracle on n = 1, 2 of every pair."""
    rng = np.random.default_rng(0)
    out = []
    for pair in range(scenes * pairs_per_scene):
        scene = f"scene{pair // pairs_per_scene}"
        for n in (1, 2):
            cov = 5.0 + n + rng.uniform(0, 2)
            for planner, d in (("coverage", cov), ("vsg", cov - rng.normal(1, 1)), ("oracle", 1.0)):
                ids = (pair, scene, f"p{pair}", f"r{pair}", n, planner)
                out.append(EpisodeResult(*ids, True, d, [d], 1, 0, 0, 0.01))
    return out


def test_the_summary_records_and_prints_the_method() -> None:
    config = BenchmarkConfig(planners=("coverage", "vsg", "oracle"), n_values=(1, 2), seed=3)
    summary = json.loads(json.dumps(summarise(_results(), config)))
    iv = summary["intervals"]
    assert iv["unit"] == "scene" and "scene-clustered" in iv["method"]
    assert "percentile" in iv["method"]
    assert (iv["clusters"], iv["trials"], iv["replicates"], iv["seed"]) == (6, 24, 2000, 3)
    assert summary["scenes"] == 6
    share = summary["vs_coverage"]["vsg"]["shorter_than_coverage"]
    assert share["scenes"] == 6 and share["trials"] == 24
    assert share["ci95"][0] <= share["value"] <= share["ci95"][1]
    text = format_benchmark_summary(summary, config)
    assert "95% intervals: percentile, scene-clustered bootstrap" in text
    assert "unit scene, 6 scenes, 24 trials, 2000 replicates, seed 3" in text
    assert "from 6 scenes" in text
    low, high = (100 * x for x in share["ci95"])
    assert f"{100 * share['value']:.1f}% [{low:.1f}, {high:.1f}]" in text
    # the same seed, the same intervals
    assert json.loads(json.dumps(summarise(_results(), config))) == summary


def test_a_one_scene_summary_prints_unknown_bounds() -> None:
    config = BenchmarkConfig(planners=("coverage", "vsg", "oracle"), n_values=(1, 2))
    summary = summarise(_results(scenes=1), config)
    assert summary["vs_coverage"]["vsg"]["shorter_than_coverage"]["ci95"] == [None, None]
    assert "[?, ?]" in format_benchmark_summary(summary, config)
