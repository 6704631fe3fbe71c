"""``benchmark --data-seeds``: one run per data set, each with the model trained on it."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from vsg_sim.benchmark.replication import checkpoint_path, train_command
from vsg_sim.cli import benchmark, train
from vsg_sim.synth import SynthConfig, cache

RUN = ["--planners", "coverage,vsg,oracle", "--split", "train", "--n", "1", "--max-pairs", "2"]
RUN += ["--record-pairs", "0", "--workers", "1"]


@pytest.fixture()
def small_default_sets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private cache where the default set of every seed is a 12-scene stand-in."""
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(
        cache, "_default_config", lambda seed: SynthConfig(num_scenes=12, seed=seed)
    )
    return tmp_path


def _train(folder: Path, data_seed: int, training_seed: int = 0) -> None:
    argv = ["--data-seed", str(data_seed), "--seed", str(training_seed), "--model", "mlp"]
    argv += ["--epochs", "1", "--patience", "1", "--no-progress", "--quiet"]
    out = checkpoint_path(folder, data_seed, training_seed)
    assert train.main([*argv, "--out", str(out)]) == 0


def test_runs_per_data_seed_summary_and_resume(
    small_default_sets: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = small_default_sets
    ck = tmp / "checkpoints"
    for seed in (3, 4):
        _train(ck, seed)
    card = json.loads(checkpoint_path(ck, 3, 0).with_suffix(".pt.json").read_text())
    assert card["data_seed"] == 3 and card["selected_on"] == "validation"
    argv = ["--data-seeds", "3,4", "--checkpoints-dir", str(ck), *RUN, "--out", str(tmp / "b")]
    assert benchmark.main(argv) == 0
    assert "# The benchmark over data sets" in capsys.readouterr().out
    doc = json.loads((tmp / "b" / "replication.json").read_text())
    assert doc["data_seeds"] == [3, 4] and doc["training_seeds"] == [0]
    assert doc["selected_on"] == "none" and doc["split"] == "train"
    assert sorted(doc["runs"].values()) == ["data3-seed0", "data4-seed0"]
    runs = {
        s: json.loads((tmp / "b" / f"data{s}-seed0" / "results.json").read_text()) for s in (3, 4)
    }
    # each run used its data set and the model trained on it
    for s, run in runs.items():
        assert run["config"]["data"] == str(tmp / "cache" / f"synthetic-v1-seed{s}")
        assert run["config"]["checkpoint"] == str(checkpoint_path(ck, s, 0))
        assert run["model_selection"]["selected_on"] == "validation"
    assert runs[3]["episodes"] != runs[4]["episodes"]  # the data sets differ
    cell = doc["headline"]["vsg: saving_fraction"]
    assert set(cell["per_data_seed"]) == {"3", "4"} and cell["reference"] == 0.0
    assert isinstance(cell["sign_holds"], bool) and cell["mean_interval_width"] is not None
    assert "| vsg: shorter_than_coverage | 0.5 |" in (tmp / "b" / "replication.md").read_text()
    # --resume takes every finished run from its journal: the same figures
    assert benchmark.main([*argv, "--resume"]) == 0
    again = json.loads((tmp / "b" / "replication.json").read_text())
    assert again["headline"] == doc["headline"]
    resumed = json.loads((tmp / "b" / "data4-seed0" / "results.json").read_text())
    assert resumed["summary"]["run"]["pairs_resumed"] == resumed["summary"]["run"]["pairs"]


def test_missing_or_foreign_checkpoints_fail_clearly(
    small_default_sets: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = small_default_sets
    ck = tmp / "checkpoints"
    _train(ck, 3)
    argv = ["--data-seeds", "3,4", "--checkpoints-dir", str(ck), *RUN, "--out", str(tmp / "b")]
    assert benchmark.main(argv) == 2
    err = capsys.readouterr().err
    assert f"{checkpoint_path(ck, 4, 0)} is missing" in err and train_command(ck, 4, 0) in err
    # a checkpoint of data seed 3 standing in for data seed 4: refused
    checkpoint_path(ck, 4, 0).write_bytes(checkpoint_path(ck, 3, 0).read_bytes())
    assert benchmark.main(argv) == 2
    assert "trained on another data set" in capsys.readouterr().err
    assert not (tmp / "b" / "data3-seed0").exists()  # nothing ran
    for bad in (
        ["--data-seeds", "3", *RUN, "--out", str(tmp / "c")],  # no --checkpoints-dir
        ["--data-seeds", "3", "--checkpoint", "x.pt", *RUN, "--out", str(tmp / "c")],
        ["--checkpoints-dir", str(ck), *RUN, "--out", str(tmp / "c")],  # without --data-seeds
        ["--data-seeds", "3,x", *RUN, "--out", str(tmp / "c")],
    ):
        assert benchmark.main(bad) == 2, bad
        assert capsys.readouterr().err.splitlines()[-1].startswith("error:"), bad


def test_planners_without_a_model_need_no_checkpoints(small_default_sets: Path) -> None:
    tmp = small_default_sets
    argv = ["--data-seeds", "3", "--training-seeds", "0,1", "--planners", "coverage,oracle"]
    argv += ["--split", "train", "--n", "1", "--max-pairs", "1", "--record-pairs", "0"]
    assert benchmark.main([*argv, "--out", str(tmp / "b")]) == 0
    doc = json.loads((tmp / "b" / "replication.json").read_text())
    assert doc["training_seeds"] == [0] and doc["checkpoints"] == {}  # one run: no model


def _figures(run: Path) -> tuple[list[dict], dict]:
    """A run's episodes without their timings, and its summary without the run's facts."""
    doc = json.loads((run / "results.json").read_text())
    episodes = [{k: v for k, v in e.items() if k != "wall_s"} for e in doc["episodes"]]
    summary = {k: v for k, v in doc["summary"].items()
               if k not in ("wall_s", "peak_rss_mb", "run", "mean_episode_wall_ms")}  # fmt: skip
    return episodes, summary


def test_later_training_seeds_reuse_the_model_free_episodes(small_default_sets: Path) -> None:
    """The runs after a data set's first take coverage's and the oracle's episodes from it:
    the same figures as playing them again, and fewer episodes played."""
    from vsg_sim.benchmark.config import BenchmarkConfig, BenchmarkError
    from vsg_sim.benchmark.replication import run_replicated_benchmark
    from vsg_sim.benchmark.runner import check_reusable, config_fingerprint
    from vsg_sim.synth import default_dataset_root

    tmp = small_default_sets
    ck = tmp / "checkpoints"
    for t in (0, 1):
        _train(ck, 3, t)
    roots = {3: default_dataset_root(3)}
    config = BenchmarkConfig(planners=("coverage", "vsg", "oracle"), split="train",
                             n_values=(1, 2), max_pairs=2, record_pairs=0)  # fmt: skip
    for reuse, name in ((True, "reused"), (False, "played")):
        run_replicated_benchmark(
            replace(config, out=tmp / name), roots, (0, 1), ck, progress=False, reuse=reuse
        )
    second = json.loads((tmp / "reused" / "data3-seed1" / "results.json").read_text())
    assert second["config"]["reuse_episodes"] == str(tmp / "reused" / "data3-seed0")
    for run in ("data3-seed0", "data3-seed1"):
        assert _figures(tmp / "reused" / run) == _figures(tmp / "played" / run)
    # not played again: the model-free episodes carry the first run's own timings
    first = json.loads((tmp / "reused" / "data3-seed0" / "results.json").read_text())
    walls = {
        d: [(e["planner"], e["wall_s"]) for e in doc["episodes"] if e["planner"] != "vsg"]
        for d, doc in (("first", first), ("second", second))
    }
    assert walls["first"] == walls["second"] and walls["first"]
    # another seed means other trials: refused, naming it
    other = replace(config, seed=1, data=roots[3])
    _, options = config_fingerprint(other, str(roots[3]))
    with pytest.raises(BenchmarkError, match="differs in: seed"):
        check_reusable(tmp / "reused" / "data3-seed0", options)
