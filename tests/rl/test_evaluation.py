"""The RL evaluation's summary: scene-clustered paired bootstrap intervals (hand-built episodes,
no env, no policy)."""

from __future__ import annotations

import json

import numpy as np

from vsg_sim.rl.evaluation import Episode, format_policy_comparison, paired_interval, summarise

NAMES = ("ppo", "coverage", "twin")


def _episodes(scenes: int, per_scene: int, scene_sd: float, seed: int = 0) -> list[Episode]:
    """Coverage drives ``1 + b_scene + e`` metres more than ppo; ``twin`` drives as ppo."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(scenes):
        b = rng.normal(0, scene_sd)
        for j in range(per_scene):
            ppo = 5.0 + rng.uniform(0, 1)
            cov = ppo + 1.0 + b + rng.normal(0, 1.0)
            out.append(
                Episode(
                    seed=k * per_scene + j,
                    scene_id=f"scene{k}",
                    prior_id=f"p{k}",
                    realised_id=f"r{k}.{j}",
                    distance={"ppo": ppo, "coverage": cov, "twin": ppo},
                    success={"ppo": True, "coverage": True, "twin": True},
                )
            )
    return out


def _width(row: dict) -> float:
    low, high = row["minus_reference_m"]["ci95"]
    return high - low


def test_intervals_are_scene_clustered() -> None:
    correlated = _episodes(100, 5, 1.0)
    alone = [Episode(e.seed, f"own{e.seed}", e.prior_id, e.realised_id, e.distance, e.success)
             for e in correlated]  # fmt: skip
    clustered = summarise(correlated, NAMES)["planners"]["coverage"]
    iid = summarise(alone, NAMES)["planners"]["coverage"]
    assert clustered["minus_reference_m"]["mean"] == iid["minus_reference_m"]["mean"]
    # sqrt((1 + 1/5) / (2/5)) = 1.73 times wider under the random-effects model
    assert 1.45 < _width(clustered) / _width(iid) < 2.1
    assert clustered["minus_reference_m"]["scenes"] == 100
    assert clustered["minus_reference_m"]["episodes"] == 500


def test_identical_planners_give_a_zero_width_interval() -> None:
    row = summarise(_episodes(10, 3, 1.0), NAMES)["planners"]["twin"]
    assert row["minus_reference_m"]["mean"] == 0.0
    assert row["minus_reference_m"]["ci95"] == [0.0, 0.0]
    assert row["minus_reference_m"]["excludes_zero"] is False
    assert row["reference_shorter_ci95"] == [0.0, 0.0]


def test_same_seed_same_interval_and_the_method_is_recorded() -> None:
    eps = _episodes(10, 3, 1.0)
    first = json.loads(json.dumps(summarise(eps, NAMES, seed=4)))
    assert first == json.loads(json.dumps(summarise(eps, NAMES, seed=4)))
    assert first != json.loads(json.dumps(summarise(eps, NAMES, seed=5)))
    iv = first["intervals"]
    assert iv["unit"] == "scene" and "scene-clustered" in iv["method"]
    assert "all their episodes kept" in iv["method"]
    assert (iv["clusters"], iv["episodes"], iv["replicates"], iv["seed"]) == (10, 30, 2000, 4)
    row = first["planners"]["coverage"]
    low, high = row["minus_reference_m"]["ci95"]
    assert low <= row["minus_reference_m"]["mean"] <= high
    assert row["minus_reference_m"]["excludes_zero"] == (low > 0 or high < 0)
    mean, lo, hi = paired_interval(
        np.array([e.distance["coverage"] for e in eps]),
        np.array([e.distance["ppo"] for e in eps]),
        [e.scene_id for e in eps],
        seed=4,
    )
    assert (round(mean, 3), round(lo, 3), round(hi, 3)) == (
        row["minus_reference_m"]["mean"],
        low,
        high,
    )


def test_the_table_prints_the_intervals_and_the_method() -> None:
    result = {"summary": summarise(_episodes(10, 3, 1.0), NAMES)}
    text = format_policy_comparison(result)
    row = result["summary"]["planners"]["coverage"]
    low, high = row["minus_reference_m"]["ci95"]
    assert f"| coverage | {row['mean_m']:.2f} |" in text
    assert f"[{low:+.2f}, {high:+.2f}]" in text
    assert "scene-clustered bootstrap" in text and "10 scenes, 30 episodes" in text


def test_one_scene_gives_no_interval() -> None:
    result = {"summary": summarise(_episodes(1, 4, 1.0), NAMES)}
    row = result["summary"]["planners"]["coverage"]
    assert row["minus_reference_m"]["ci95"] == [None, None]
    assert row["minus_reference_m"]["excludes_zero"] is False
    assert "[?, ?]" in format_policy_comparison(result)
    json.dumps(result, allow_nan=False)  # no NaN in the file
