"""Tests of the long-term benchmark (``python -m vsg_sim.benchmark --visits T``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.benchmark import BenchmarkError
from vsg_sim.benchmark.long_term import LongTermConfig, run_long_term
from vsg_sim.benchmark.long_term_report import AGENTS
from vsg_sim.cli.benchmark import main as benchmark_main
from vsg_sim.recording.reader import read_recording
from vsg_sim.synth import SynthConfig, write_synthetic

VISITS = 3
#: What a run's JSON holds that depends on the machine, not on the seed.
RUN_KEYS = ("wall_s", "peak_rss_mb", "config")


@pytest.fixture(scope="module")
def visits_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = SynthConfig(num_scenes=12, seed=4, visits=VISITS, splits=(6, 3, 3))
    return write_synthetic(tmp_path_factory.mktemp("visits") / "data", config)


def _config(root: Path, out: Path, **kw: object) -> LongTermConfig:
    base = {"visits": VISITS, "n": 2, "data": root, "out": out, "bootstrap": 20, "draws": 20}
    return LongTermConfig(**{**base, **kw})  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def run(visits_root: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("lt") / "run"
    return out, run_long_term(_config(visits_root, out), progress=False)


def test_every_agent_every_visit_and_the_outputs(run: tuple[Path, dict]) -> None:
    out, doc = run
    for name in ("long_term.json", "long_term.md", "long_term.png", "long_term.rrd"):
        assert (out / name).stat().st_size > 0
    assert sorted(doc["distance"]) == [str(t) for t in range(1, VISITS + 1)]
    for row in doc["distance"].values():
        assert set(AGENTS) <= set(row)
        assert row["oracle"]["mean"] <= row["coverage"]["mean"] + 1e-9
    assert doc["selected_on"] == "validation" and doc["strengths"]["selected_on"] == "validation"
    assert doc["distance_interval"]["unit"] == "scene"
    for row in doc["prediction"].values():
        assert {"static", "online", "history"} <= set(row)
    # before any observation the online belief is DeltaVSG's prediction: visit 1 equal
    first = doc["prediction"]["1"]
    assert first["online"]["position"]["auroc"] == first["static"]["position"]["auroc"]
    assert first["history"]["position"]["auroc"] == pytest.approx(0.5)
    summary = read_recording(out / "long_term.rrd")
    assert len(summary.episodes) == VISITS  # one recording episode per visit of the place


def test_same_seed_same_figures_and_resume_is_identical(
    visits_root: Path, run: tuple[Path, dict], tmp_path: Path
) -> None:
    _, doc = run
    again = run_long_term(_config(visits_root, tmp_path / "again"), progress=False)
    resumed = run_long_term(_config(visits_root, tmp_path / "again"), progress=False, resume=True)

    def strip(d: dict) -> str:  # JSON text: NaN (a visit no place could score) equals NaN
        return json.dumps({k: v for k, v in d.items() if k not in RUN_KEYS}, sort_keys=True)

    assert strip(again) == strip(doc) == strip(resumed)


def test_the_belief_agents_learn_only_from_what_they_sensed(run: tuple[Path, dict]) -> None:
    out, _ = run
    doc = json.loads((out / "long_term.json").read_text())
    sensed = doc["sensed_per_visit"]
    assert 0 < sensed["online"] and sensed["coverage"] >= sensed["online"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"visits": 0}, "--visits"),
        ({"n": 0}, "--n"),
        ({"planner": "coverage"}, "only the model's probabilities"),
        ({"planner": "nope"}, "--planners"),
        ({"split": "train"}, "--split"),
    ],
)
def test_bad_options_are_refused(
    visits_root: Path, tmp_path: Path, kwargs: dict, message: str
) -> None:
    with pytest.raises(BenchmarkError, match=message):
        _config(visits_root, tmp_path / "x", **kwargs)


def test_a_single_visit_set_is_refused_with_the_command_to_write_one(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--visits", "5", "--data", str(synthetic_root), "--out", str(tmp_path / "o")]
    assert benchmark_main(argv) == 2
    err = capsys.readouterr().err
    assert "generate --visits 5" in err and not (tmp_path / "o" / "long_term.json").exists()


def test_cli_refuses_several_n_values(visits_root: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    argv = ["--visits", "3", "--data", str(visits_root), "--n", "1,2", "--out", str(tmp_path / "o")]
    assert benchmark_main(argv) == 2
    assert "one --n value" in capsys.readouterr().err


def test_cli_quick_run_prints_both_tables(visits_root: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    argv = ["--visits", "3", "--data", str(visits_root), "--quick", "--n", "1",
            "--out", str(tmp_path / "q")]  # fmt: skip
    assert benchmark_main(argv) == 0
    out = capsys.readouterr().out
    assert "Mean distance to n" in out and "expected within-class" in out
    doc = json.loads((tmp_path / "q" / "long_term.json").read_text())
    assert doc["places"] == 3 and np.isfinite(doc["distance"]["1"]["coverage"]["mean"])
