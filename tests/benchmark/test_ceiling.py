"""The Bayes-optimal ceiling in the benchmark: each episode says whether its DP was exact, and
the summary gives every planner's share of the achievable saving on the exact trials."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.benchmark.run_helpers import small_config
from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.benchmark.config import (
    CEILING_PLANNER,
    EpisodeResult,
    episode_from_json,
    episode_to_json,
)
from vsg_sim.benchmark.summary import summarise

JOINT = "bayes_optimal_joint_true"


def _result(
    pair: int, scene: str, planner: str, d: float, exact: bool | None = None
) -> EpisodeResult:
    return EpisodeResult(
        pair=pair,
        scene_id=scene,
        prior_id=scene,
        realised_id=f"{scene}-r",
        n=1,
        planner=planner,
        success=True,
        distance=d,
        distance_to_change=[d],
        steps=1,
        false_detections=0,
        sim_steps=0,
        wall_s=0.0,
        info={} if exact is None else {"exact": exact},
    )


def test_share_of_the_achievable_saving_counts_only_exact_trials(tmp_path: Path) -> None:
    # three trials on three scenes; the ceiling's DP was exact on the first two only
    rows = {  # pair: (coverage, planner, ceiling, oracle, exact)
        0: (10.0, 7.0, 6.0, 4.0, True),
        1: (8.0, 6.0, 4.0, 2.0, True),
        2: (9.0, 9.0, 9.0, 1.0, False),
    }
    results = []
    for pair, (cov, p, ceil, orc, exact) in rows.items():
        scene = f"s{pair}"
        results += [
            _result(pair, scene, "coverage", cov),
            _result(pair, scene, "expected_distance", p),
            _result(pair, scene, CEILING_PLANNER, ceil, exact),
            _result(pair, scene, "oracle", orc),
        ]
    config = BenchmarkConfig(
        planners=("coverage", "expected_distance", CEILING_PLANNER, "oracle"),
        n_values=(1,),
        out=tmp_path,
    )
    vs = summarise(results, config)["vs_ceiling"]
    assert vs["ceiling"] == CEILING_PLANNER and vs["exact_trials"] == 2 and vs["exact_scenes"] == 2
    entry = vs["planners"]["expected_distance"]
    # (3 + 2) / (4 + 4) of the achievable saving; (3 + 2) / (6 + 6) of the clairvoyant one
    assert entry["achievable_saving_fraction"]["value"] == pytest.approx(5 / 8)
    assert entry["clairvoyant_saving_fraction"]["value"] == pytest.approx(5 / 12)
    assert entry["achievable_saving_fraction"]["trials"] == 2
    assert CEILING_PLANNER not in vs["planners"]
    assert vs["planners"]["oracle"]["achievable_saving_fraction"]["value"] == pytest.approx(12 / 8)


def test_info_is_written_only_when_a_planner_reports_one() -> None:
    plain = _result(0, "s", "coverage", 1.0)
    assert "info" not in episode_to_json(plain)  # results of other planners stay as before
    dp = _result(0, "s", CEILING_PLANNER, 1.0, exact=True)
    assert episode_to_json(dp)["info"] == {"exact": True}
    assert episode_from_json(episode_to_json(dp)).info == {"exact": True}
    assert episode_from_json(episode_to_json(plain)).info == {}


@pytest.fixture(scope="module")
def small_scenes_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Scenes of at most 14 candidates (``data generate --objects-per-scan 12 --max-objects
    18``): where the ceiling's DP is exact."""
    from vsg_sim.synth import SynthConfig, write_synthetic

    config = SynthConfig(num_scenes=10, seed=3, objects_per_scan=12, max_objects=18)
    return write_synthetic(tmp_path_factory.mktemp("small") / "data", config)


@pytest.mark.parametrize("scenes", ["small", "default"])
def test_bayes_optimal_planners_in_a_benchmark_run(
    scenes: str, small_scenes_root: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    root = small_scenes_root if scenes == "small" else synthetic_root
    planners = ("coverage", "bayes_optimal", CEILING_PLANNER, JOINT, "oracle")
    pairs = 6 if scenes == "small" else 2
    config = small_config(root, tmp_path, planners=planners, n_values=(1, 2), max_pairs=pairs)
    run_benchmark(config, progress=False)
    doc = json.loads((tmp_path / "results.json").read_text())
    dp = [e for e in doc["episodes"] if e["planner"] in planners[1:4]]
    assert dp and all(set(e["info"]) >= {"exact", "fallback"} for e in dp)
    exact = [e for e in dp if e["planner"] == CEILING_PLANNER and e["info"]["exact"]]
    vs = doc["summary"]["vs_ceiling"]
    assert vs["exact_trials"] == len(exact)
    # small scenes: every trial exact; the tiny default set's scenes hold 16-50 candidates
    assert len(exact) == (doc["summary"]["trials"] if scenes == "small" else 0)
    for e in exact:  # an exact episode carries the DP's expected metres from the start
        assert e["info"]["fallback"] is None and e["info"]["expected_distance"] >= 0
    summary_md = (tmp_path / "summary.md").read_text()
    assert "Bayes-optimal ceiling" in summary_md
    joint = [e for e in dp if e["planner"] == JOINT]
    if scenes == "small":  # the joint law's optimum, from the generator's sampled futures
        assert all(e["info"]["exact"] and e["info"]["futures"] == 128 for e in joint)
        assert all(e["info"]["expected_distance"] >= 0 for e in joint)
        m = vs["mean_expected_optimum"]
        assert m["trials"] == len(exact) and 0 <= m["joint"] and 0 <= m["independent"]
        assert "joint_achievable_saving_fraction" in vs["planners"]["bayes_optimal"]
        assert "joint law's expected saving" in summary_md
    else:
        assert all(not e["info"]["exact"] and e["info"]["expected_distance"] is None for e in joint)
    if scenes == "small":
        # the oracle drives no more than the ceiling on any trial: its share is >= 1
        assert vs["planners"]["oracle"]["achievable_saving_fraction"]["value"] >= 1 - 1e-9
        assert "share of achievable saving" in summary_md
    else:
        assert "no trial small enough" in summary_md
        assert all(e["info"]["fallback"] == "expected_distance" for e in dp)
    assert not any("info" in e for e in doc["episodes"] if e["planner"] in ("coverage", "oracle"))
    assert np.isfinite([e["distance"] for e in dp]).all()
