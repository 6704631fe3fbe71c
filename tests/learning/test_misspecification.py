"""``experiments --table misspecification`` on the tiny synthetic set (12 scenes, seed 3): the
generator's settings share their scenes, the outputs agree, the diagonal is the context study's
model, the rate-shift rows exist, a resume reproduces the run and bad values are refused."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vsg_sim.cli import experiments
from vsg_sim.runtime import verify_outputs
from vsg_sim.runtime.journal import read_journal

PNG = b"\x89PNG\r\n\x1a\n"
FAST = ["--seeds", "0", "--epochs", "1", "--patience", "1", "--draws", "100", "--bootstrap", "20"]
FAST += ["--futures", "2", "--no-progress", "--quiet", "--table", "misspecification"]
GRID = ["--train-strengths", "1,2", "--test-strengths", "0,1", "--rate-scales", "2"]
JOB = "study-misspecification"


def _equal(a: Any, b: Any) -> bool:
    """Frozen dataclasses of numpy arrays compared field by field."""
    if dataclasses.is_dataclass(a):
        return all(_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray):
        return bool(np.array_equal(a, b))
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def test_settings_share_scenes_and_the_default_is_untouched() -> None:
    from vsg_sim.synth import SynthConfig, calibration_report, generate

    base = SynthConfig(num_scenes=12, seed=3)
    assert "class_rate_scale" not in base.to_json()  # the default file stays byte-identical
    ref, ref_truth = generate(base)
    moved = {}
    for changes in ({"context_strength": 0.0}, {"context_strength": 2.0},
                    {"class_rate_scale": 0.5}, {"class_rate_scale": 2.0}):  # fmt: skip
        ds, truth = generate(dataclasses.replace(base, **changes))
        for a, b in zip(ds.scenes, ref.scenes, strict=True):
            assert (a.scene_id, a.split) == (b.scene_id, b.split)
            assert _equal(a.reference, b.reference)
            assert [s.scan_id for s in a.rescans] == [s.scan_id for s in b.rescans]
        moved[changes.get("class_rate_scale")] = calibration_report(ds, truth)["moved_rate"]
    same, _ = generate(dataclasses.replace(base, class_rate_scale=1.0))
    assert _equal(same, ref)
    mid = calibration_report(ref, ref_truth)["moved_rate"]
    assert moved[0.5] < mid < moved[2.0]


@pytest.fixture(scope="module")
def run(
    synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, dict[str, Any]]:
    """One tiny run: s_train 1, 2 x s_test 0, 1 and the rate shift x2 (4 training runs)."""
    mp = pytest.MonkeyPatch()
    base = tmp_path_factory.mktemp("misspec")
    mp.setenv("VSG_SIM_CACHE", str(base / "cache"))
    try:
        out = base / "a"
        args = ["--data", str(synthetic_root), "--out", str(out), *FAST, *GRID]
        assert experiments.main(args) == 0
    finally:
        mp.undo()
    return out, json.loads((out / "misspecification.json").read_text())


def test_outputs_exist_and_agree(run: tuple[Path, dict[str, Any]]) -> None:
    out, doc = run
    assert doc["selected_on"] == "validation" and doc["split"] == "validation"
    assert doc["candidates"] == [f"{m} s_train={s}" for s in (1, 2)
                                 for m in ("deltavsg", "class_prior")]  # fmt: skip
    assert doc["tests"] == ["s=0", "s=1", "s=1 rates x2"]
    assert [(c["train_strength"], c["test"]) for c in doc["cells"]] == [
        (s, t) for s in (1.0, 2.0) for t in doc["tests"]
    ]
    md = (out / "misspecification.md").read_text()
    assert md == doc["markdown"] and "python -m vsg_sim.experiments" in md
    for c in doc["cells"]:
        d = c["differences"]["deltavsg - class_prior"]["position"]["expected_auroc_within_class"]
        assert (d["method"], d["unit"], d["replicates"]) == ("BCa", "scene", 20)
        for v in ("state", "position", "instance"):
            prior = c["rows"]["class_prior"][v]["auroc_within_class"]["mean"]
            assert prior in (None, 0.5)  # a class prior ranks nothing within a class
        row = f"| {c['train_strength']:g} | {c['test']} | "
        assert row in md
        if c["negative_transfer"]:
            assert "**NT**" in md
    assert (out / "misspecification.png").read_bytes()[:8] == PNG
    assert {*doc["tests"]} == {r["test"] for r in doc["test_sets"]}
    assert {"misspecification.json", "misspecification.md", "misspecification.png"} <= set(
        verify_outputs(out, JOB)["files"]
    )
    assert len(read_journal(out / f"{JOB}.journal.jsonl", JOB).records) == 4


def test_rate_shift_rows(run: tuple[Path, dict[str, Any]]) -> None:
    _, doc = run
    shifted = [c for c in doc["cells"] if c["test_rate_scale"] == 2.0]
    assert [(c["train_strength"], c["test_strength"]) for c in shifted] == [(1.0, 1.0), (2.0, 1.0)]
    refs = {r["test"]: r for r in doc["test_sets"]}
    assert refs["s=1 rates x2"]["data"] != refs["s=1"]["data"]


def test_the_diagonal_is_the_context_studys_model(
    run: tuple[Path, dict[str, Any]], synthetic_root: Path
) -> None:
    """s_train == s_test = 1: the context study's task (same data set, same TrainConfig)
    trains the model whose scores the misspecification run holds for its own set."""
    from vsg_sim.data import load_dataset
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.learning.expected import ExpectedConfig
    from vsg_sim.learning.experiments.studies import (
        STUDY_CODEC,
        StudyContext,
        StudyPlan,
        StudyTask,
        load_study_data,
        score_run,
    )

    out, _ = run
    plan = StudyPlan(seeds=(0,), epochs=1, patience=1, futures=2, expected=ExpectedConfig())
    journal = read_journal(out / f"{JOB}.journal.jsonl", JOB)
    held = {}
    for encoded in journal.tasks:
        task = STUDY_CODEC.task_from_json(encoded)
        result = STUDY_CODEC.result_from_json(journal.records[task.key].result)
        held[task.root, task.config.model] = (task, result)
    taxonomy = default_taxonomy()
    data = load_study_data(synthetic_root, load_dataset(synthetic_root, taxonomy), taxonomy)
    task, result = held[str(synthetic_root), "deltavsg"]
    assert task.config == plan.config("deltavsg", 0) and len(task.score_on) == 2
    context_run = score_run(StudyContext(data), StudyTask(str(synthetic_root), task.config))
    np.testing.assert_array_equal(context_run.scores, result.scores)


def test_resume_of_a_finished_run_reproduces_it(
    run: tuple[Path, dict[str, Any]], synthetic_root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out, doc = run
    monkeypatch.setenv("VSG_SIM_CACHE", str(out.parent / "cache"))
    args = ["--data", str(synthetic_root), "--out", str(out), *FAST, *GRID, "--resume"]
    assert experiments.main(args) == 0
    again = json.loads((out / "misspecification.json").read_text())
    for d in (doc, again):
        d.pop("runs"), d.pop("command"), d.pop("markdown")
    assert again == doc


def test_bad_values_are_refused(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    for flags, named in (
        (["--train-strengths", "5"], "--train-strengths"),
        (["--test-strengths", "a"], "--test-strengths"),
        (["--rate-scales", "0"], "--rate-scales"),
        (["--strengths", "1"], "--train-strengths"),
        (["--models", "deltavsg"], "class_prior"),
    ):
        args = ["--data", str(synthetic_root), "--out", str(tmp_path / "x"), *FAST, *flags]
        assert experiments.main(args) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and named in err, err
    assert not (tmp_path / "x" / "misspecification.json").exists()
