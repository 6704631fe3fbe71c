"""Smoke runs of ``python -m vsg_sim.benchmark`` that read their own outputs back."""

import csv
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.benchmark import BenchmarkConfig, BenchmarkError, run_benchmark
from vsg_sim.cli.benchmark import main, parse_n
from vsg_sim.cli.review import main as review_main
from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT
from vsg_sim.recording.reader import read_recording
from vsg_sim.recording.web import rerun_executable

NO_MODEL = ("coverage", "class_prior", "vsg_true_prob", "oracle")


@pytest.fixture(scope="module")
def run(synthetic_root: Path, tmp_path_factory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("bench")
    config = BenchmarkConfig(
        data=synthetic_root, planners=NO_MODEL, n_values=(1, 2), max_pairs=3, out=out
    )
    return run_benchmark(config, progress=False), out


def test_outputs_are_consistent(run) -> None:
    doc, out = run
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["summary"]["trials"] == doc["summary"]["trials"] > 0
    episodes = on_disk["episodes"]
    assert len(episodes) == doc["summary"]["trials"] * len(NO_MODEL)
    with open(out / "episodes.csv") as f:
        assert len(list(csv.DictReader(f))) == len(episodes)
    assert (out / "distance_to_n.png").read_bytes()[:4] == b"\x89PNG"
    assert "| coverage |" in (out / "summary.md").read_text()
    # every planner visits each object at most once and stops when n changes are found
    for e in episodes:
        assert len(e["distance_to_change"]) <= e["n"]
        if e["success"]:
            assert len(e["distance_to_change"]) == e["n"]
            assert e["distance"] == pytest.approx(e["distance_to_change"][-1], abs=1e-3)


def test_undetectable_changes_are_reported(run) -> None:
    """Every played pair's counted and detectable changes, per scene and in all; no pair plays
    an n above its detectable changes, and the summary says how many no planner could find."""
    doc, out = run
    d = doc["summary"]["detectability"]
    assert d["pairs"] == doc["summary"]["pairs"]
    assert sum(s["pairs"] for s in d["per_scene"].values()) == d["pairs"]
    assert d["counted"] == sum(s["counted"] for s in d["per_scene"].values())
    assert 0 < d["detectable"] <= d["counted"]
    assert all(0 <= s["detectable"] <= s["counted"] for s in d["per_scene"].values())
    assert d["undetectable_share"] == pytest.approx(1 - d["detectable"] / d["counted"], abs=1e-4)
    assert max(e["n"] for e in doc["episodes"]) <= max(
        s["detectable"] for s in d["per_scene"].values()
    )
    assert "cannot be seen from any viewpoint" in (out / "summary.md").read_text()


def test_oracle_is_never_longer(run) -> None:
    doc, _ = run
    by_trial: dict = {}
    for e in doc["episodes"]:
        if e["success"]:
            by_trial.setdefault((e["pair"], e["n"]), {})[e["planner"]] = e["distance"]
    for trial, d in by_trial.items():
        if "oracle" in d:
            # driven distances follow the real world, planned ones the prior map: small slack
            assert d["oracle"] <= min(d.values()) + 0.3, trial


def test_recording_and_review(run, capsys) -> None:
    _, out = run
    s = read_recording(out / "benchmark.rrd")
    assert set(s.planners) == set(NO_MODEL)
    assert s.episodes and all(s.objects_per_episode[e] > 0 for e in s.episodes)
    # paths lie on the floor (the synthetic floor's top is z = 0), not at z = yaw
    z = np.concatenate([pts[:, 2] for pts in s.trajectories.values()])
    assert len(z) and (z > 0).all() and (z < 0.5).all()
    assert "Wall time" not in s.summary_markdown
    assert review_main([str(out / "benchmark.rrd"), "--png", str(out / "review.png")]) == 0
    assert "episodes:" in capsys.readouterr().out


def test_same_seed_same_numbers(synthetic_root: Path, tmp_path: Path, run) -> None:
    doc, _ = run
    again = run_benchmark(
        BenchmarkConfig(
            data=synthetic_root, planners=NO_MODEL, n_values=(1, 2), max_pairs=3, out=tmp_path
        ),
        progress=False,
    )
    strip = lambda eps: [{k: v for k, v in e.items() if k != "wall_s"} for e in eps]  # noqa: E731
    assert strip(again["episodes"]) == strip(doc["episodes"])
    # and the recordings: no wall time in them, so `rerun rrd compare` finds them equal
    compare = [str(rerun_executable()), "rrd", "compare"]
    files = [str(run[1] / "benchmark.rrd"), str(tmp_path / "benchmark.rrd")]
    assert subprocess.run([*compare, *files], capture_output=True).returncode == 0


@pytest.mark.skipif(not DEFAULT_CHECKPOINT.exists(), reason="no shipped DeltaVSG checkpoint")
def test_model_planners_run(synthetic_root: Path, tmp_path: Path) -> None:
    doc = run_benchmark(
        BenchmarkConfig(
            data=synthetic_root,
            planners=("coverage", "vsg", "expected_distance", "adaptive", "oracle"),
            n_values=(1,),
            max_pairs=2,
            out=tmp_path,
        ),
        progress=False,
    )
    assert {e["planner"] for e in doc["episodes"]} == {
        "coverage",
        "vsg",
        "expected_distance",
        "adaptive",
        "oracle",
    }
    assert "own_vs_vsg" in doc["summary"]


def test_bad_input_fails_before_work(tmp_path: Path, capsys) -> None:
    with pytest.raises(BenchmarkError, match="coverage"):
        BenchmarkConfig(planners=("coverag",))
    with pytest.raises(BenchmarkError, match="n values"):
        BenchmarkConfig(n_values=(0,))
    with pytest.raises(BenchmarkError, match="--n"):
        parse_n("one-two")
    assert main(["--planners", "nope", "--out", str(tmp_path)]) == 2
    assert "unknown planner 'nope'" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--out", str(blocker / "sub"), "--planners", "coverage"]) == 2
    assert "cannot create output folder" in capsys.readouterr().err


def test_paper_protocol_counts_only_labelled_state_and_position(
    synthetic_root: Path, tmp_path: Path
) -> None:
    from vsg_sim.benchmark.priors import inspectable_rows
    from vsg_sim.benchmark.protocol import PROTOCOLS
    from vsg_sim.data import load_dataset
    from vsg_sim.data.labels import pair_labels
    from vsg_sim.data.taxonomy import default_taxonomy

    config = BenchmarkConfig(
        data=synthetic_root,
        planners=("coverage", "oracle"),
        n_values=(1, 2, 3),
        max_pairs=4,
        out=tmp_path,
        protocol=PROTOCOLS["paper"],
    )
    doc = run_benchmark(config, progress=False)
    assert doc["config"]["protocol"]["preset"] == "paper"
    assert doc["config"]["protocol"]["changes"] == ["state", "position"]
    summary = (tmp_path / "summary.md").read_text()
    assert "Protocol `paper`" in summary and "| ties |" in summary
    assert "ties_with_coverage" in doc["summary"]["vs_coverage"]["oracle"]
    dataset = load_dataset(synthetic_root)
    taxonomy = default_taxonomy()
    for e in doc["episodes"]:
        scene = dataset.scene(e["scene_id"])
        lab = pair_labels(scene, e["prior_id"], e["realised_id"])
        rows = inspectable_rows(scene.scan(e["prior_id"]).objects, taxonomy)
        counted = int(np.any((lab.y & lab.mask)[rows][:, :2], axis=1).sum())
        assert e["n"] <= counted  # trials need n labelled state / position changes
        assert e["success"] and e["sim_steps"] == 0  # labels read: nothing drives
    # the oracle is the shortest on the plan geometry, never on the target's: it may lose
    assert doc["summary"]["success_rate"] == {"coverage": 1.0, "oracle": 1.0}


def test_changes_switch_limits_what_counts(synthetic_root: Path, tmp_path: Path) -> None:
    from vsg_sim.benchmark.protocol import Protocol

    common = dict(data=synthetic_root, planners=("coverage",), n_values=(1, 2, 3), max_pairs=6)
    every = run_benchmark(BenchmarkConfig(**common, out=tmp_path / "a"), progress=False)
    moved = run_benchmark(
        BenchmarkConfig(**common, out=tmp_path / "b", protocol=Protocol(changes=("position",))),
        progress=False,
    )
    # fewer changes count: never more trials, and coverage drives at least as far to find n
    assert moved["summary"]["trials"] <= every["summary"]["trials"]
    d_every = {(e["pair"], e["n"]): e["distance"] for e in every["episodes"] if e["success"]}
    d_moved = {(e["pair"], e["n"]): e["distance"] for e in moved["episodes"] if e["success"]}
    shared = set(d_every) & set(d_moved)
    assert shared
    assert all(d_moved[k] >= d_every[k] - 1e-9 for k in shared)


def test_viewpoint_sensing_runs_through_the_env(synthetic_root: Path, tmp_path: Path) -> None:
    from vsg_sim.benchmark.protocol import Protocol

    doc = run_benchmark(
        BenchmarkConfig(
            data=synthetic_root,
            planners=("coverage", "oracle"),
            n_values=(1, 2),
            max_pairs=2,
            out=tmp_path,
            protocol=Protocol(sensing="viewpoint"),
        ),
        progress=False,
    )
    assert doc["config"]["protocol"]["sensing"] == "viewpoint"
    assert all(e["sim_steps"] > 0 for e in doc["episodes"])  # the base drove
    assert "no lower bound" in (tmp_path / "summary.md").read_text()
