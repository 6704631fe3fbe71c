"""The paper's tables over data sets (``experiments --data-seeds``) and the spread statistics."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vsg_sim.cli import experiments
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.experiments import Plan
from vsg_sim.learning.experiments.replication import (
    JOB,
    format_spread,
    run_replicated_experiments,
    spread,
)
from vsg_sim.runtime import verify_outputs
from vsg_sim.runtime.run_folder import journal_name, run_dir_name
from vsg_sim.synth import SynthConfig, write_synthetic

PLAN = Plan(seeds=(0, 1), models=("mlp", "class_prior"), tables=("table1",), epochs=1, patience=1)


@pytest.fixture(scope="module")
def two_sets(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """Two 12-scene synthetic sets of different data seeds."""
    base = tmp_path_factory.mktemp("replication")
    return {
        s: write_synthetic(base / f"data{s}", SynthConfig(num_scenes=12, seed=s)) for s in (3, 4)
    }


def test_spread_keeps_the_three_spreads_apart() -> None:
    cell = spread(
        {0: [0.6, 0.7], 1: [0.8, 0.8], 2: [0.9, None]},
        {0: [[0.5, 0.7], [0.6, 0.9]], 1: [None, [0.7, 0.9]], 2: [[0.8, 1.0], None]},
        reference=0.5,
    )
    assert cell["mean"] == pytest.approx((0.65 + 0.8 + 0.9) / 3)
    assert cell["std_between_data_sets"] == pytest.approx(0.125830, abs=1e-6)  # ddof=1
    # the training-seed std of data sets with two values: 0.0707 and 0
    assert cell["mean_training_seed_std"] == pytest.approx(0.0707107 / 2, abs=1e-6)
    assert cell["mean_interval_width"] == pytest.approx((0.2 + 0.3 + 0.2 + 0.2) / 4)
    assert cell["sign"] == "+" and cell["sign_holds"] is True
    assert cell["per_data_seed"]["2"] == {
        "mean": 0.9,
        "training_seed_std": None,
        "values": [0.9, None],
    }
    mixed = spread({0: [0.1], 1: [-0.2]}, reference=0.0)
    assert mixed["sign"] == "mixed" and mixed["sign_holds"] is False
    assert mixed["mean_training_seed_std"] is None and mixed["mean_interval_width"] is None
    assert "sign" not in spread({0: [0.1]})
    assert format_spread(cell).startswith("0.783 ± 0.126 (seeds ± 0.035; CI 0.225)")
    assert format_spread(mixed, signed=True).endswith("✗")


def test_replicated_table1_structure_and_resume(two_sets: dict[int, Path], tmp_path: Path) -> None:
    tax = default_taxonomy()
    doc = run_replicated_experiments(two_sets, tax, PLAN, tmp_path / "a", progress=False)
    assert doc["data_seeds"] == [3, 4] and doc["training_seeds"] == [0, 1]
    assert doc["split"] == "test" and doc["selected_on"] == "validation"
    assert doc["runs"] == 2 * 2 * 2 and doc["runs_resumed"] == 0
    manifest = verify_outputs(tmp_path / "a", JOB)
    assert {"replication.json", "replication.md"} <= set(manifest["files"])
    written = json.loads((tmp_path / "a" / "replication.json").read_text())
    assert set(written["per_data_seed"]) == {"3", "4"}
    rows = written["summary"]["table1"]["auroc"]
    assert set(rows) == {"mlp", "class_prior", "bayes_oracle"}
    for v in ("state", "position", "instance"):
        cell = rows["class_prior"][v]
        assert set(cell["per_data_seed"]) == {"3", "4"} and cell["data_sets"] == 2
        assert cell["mean_training_seed_std"] == pytest.approx(0.0)  # deterministic
    # the data sets differ: so do the class prior's figures on them
    per = rows["class_prior"]["position"]["per_data_seed"]
    assert per["3"]["mean"] != per["4"]["mean"]
    diff = written["summary"]["table1"]["differences"]["mlp - class_prior"]["state"]
    assert diff["reference"] == 0.0 and isinstance(diff["sign_holds"], bool)
    md = (tmp_path / "a" / "replication.md").read_text()
    assert "| mlp - class_prior |" in md and "data 4 instance" in md
    # an interrupted run (3 of 8 runs journalled) resumes with the same figures
    live = tmp_path / "b" / run_dir_name(JOB)
    live.mkdir(parents=True)
    lines = (tmp_path / "a" / journal_name(JOB)).read_bytes().splitlines(True)
    (live / journal_name(JOB)).write_bytes(b"".join(lines[:4]))
    again = run_replicated_experiments(
        two_sets, tax, PLAN, tmp_path / "b", progress=False, resume=True
    )
    assert again["runs_resumed"] == 3
    assert again["summary"] == doc["summary"]


def test_data_seeds_cli(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--data-seeds`` generates (here: 12-scene stand-ins through the cache's hook) the set of
    every seed and replicates the tables; it refuses ``--data`` and the studies."""
    from vsg_sim.synth import cache

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(
        cache, "_default_config", lambda seed: SynthConfig(num_scenes=12, seed=seed)
    )
    argv = ["--out", str(tmp_path / "out"), "--seeds", "0", "--epochs", "1", "--patience", "1"]
    argv += ["--tables", "1", "--models", "class_prior", "--no-progress", "--quiet"]
    assert experiments.main([*argv, "--data-seeds", "1,2"]) == 0
    doc = json.loads((tmp_path / "out" / "replication.json").read_text())
    assert doc["data_seeds"] == [1, 2]
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == [
        "synthetic-v1-seed1",
        "synthetic-v1-seed2",
    ]
    capsys.readouterr()
    for extra in (
        ["--data-seeds", "1,1"],
        ["--data-seeds", "1", "--data", str(tmp_path / "cache" / "synthetic-v1-seed1")],
        ["--data-seeds", "1", "--table", "expected"],
    ):
        assert experiments.main([*argv, *extra]) == 2, extra
        assert capsys.readouterr().err.startswith("error:")
