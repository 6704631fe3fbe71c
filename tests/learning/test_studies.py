"""Smoke tests of ``experiments --table expected|futures|context`` on the tiny synthetic set."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vsg_sim.cli import experiments
from vsg_sim.runtime import verify_outputs
from vsg_sim.runtime.journal import read_journal

PNG = b"\x89PNG\r\n\x1a\n"
FAST = ["--seeds", "0", "--epochs", "1", "--patience", "1", "--draws", "100", "--bootstrap", "20"]
FAST += ["--futures", "2", "--no-progress", "--quiet"]


def _figures(rows: dict) -> dict:
    """The rows without what a rerun changes (its seconds and memory)."""
    return {
        name: {k: v for k, v in row.items() if k not in ("seconds", "peak_rss_mb")}
        for name, row in rows.items()
    }


def _run(root: Path, out: Path, *extra: str) -> None:
    assert experiments.main(["--data", str(root), "--out", str(out), *FAST, *extra]) == 0


def test_expected_table_and_its_resume(synthetic_root: Path, tmp_path: Path) -> None:
    models = ("--table", "expected", "--models", "mlp,class_prior")
    _run(synthetic_root, tmp_path / "a", *models)
    res = json.loads((tmp_path / "a" / "expected.json").read_text())
    assert set(res["rows"]) == {
        "mlp", "class_prior", "ideal_class_prior", "activity_blind_oracle", "bayes_oracle"
    }  # fmt: skip
    assert list(res["differences"]) == ["mlp - class_prior"]
    cell = res["differences"]["mlp - class_prior"]["position"]["expected_auroc"]
    assert (cell["method"], cell["unit"], cell["replicates"]) == ("BCa", "scene", 20)
    assert cell["clusters"] == res["scenes"] == res["interval"]["clusters"]
    assert "auroc_within_class_pairs_t0.25" in res["rows"]["mlp"]["position"]
    md = (tmp_path / "a" / "expected.md").read_text()
    assert "| row | **E entries t=0** |" in md and "E pairs t=0.5" in md and "BCa" in md
    for v in ("state", "position", "instance"):
        oracle, prior = res["rows"]["bayes_oracle"][v], res["rows"]["class_prior"][v]
        assert oracle["brier"]["mean"] <= prior["brier"]["mean"]
        assert prior["auroc_within_class"]["mean"] in (None, 0.5)
    assert (tmp_path / "a" / "expected.png").read_bytes()[:8] == PNG
    assert "| mlp - class_prior |" in (tmp_path / "a" / "expected.md").read_text()
    manifest = verify_outputs(tmp_path / "a", "study-expected")
    assert {"expected.json", "expected.md", "expected.png"} <= set(manifest["files"])
    journal = read_journal(tmp_path / "a" / "study-expected.journal.jsonl", "study-expected")
    assert len(journal.records) == 2
    # an interrupted study (one of its two runs journalled) resumes with the same numbers
    live = tmp_path / "b" / ".study-expected-run"
    live.mkdir(parents=True)
    lines = (tmp_path / "a" / "study-expected.journal.jsonl").read_bytes().splitlines(True)
    (live / "study-expected.journal.jsonl").write_bytes(b"".join(lines[:2]))
    # without --resume a new run refuses to mix with the interrupted one (exit 2, one line)
    assert experiments.main(["--data", str(synthetic_root), "--out", str(tmp_path / "b"),
                             *FAST, *models]) == 2  # fmt: skip
    _run(synthetic_root, tmp_path / "b", *models, "--resume")
    again = json.loads((tmp_path / "b" / "expected.json").read_text())
    assert _figures(again["rows"]) == _figures(res["rows"]) and not live.exists()
    resumed = read_journal(tmp_path / "b" / "study-expected.journal.jsonl", "study-expected")
    assert resumed.header["run_id"] == journal.header["run_id"]


def test_futures_and_context_tables(
    synthetic_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _run(synthetic_root, tmp_path / "f", "--table", "futures", "--models", "class_prior",
         "--futures-list", "1,3")  # fmt: skip
    fut = json.loads((tmp_path / "f" / "futures.json").read_text())
    assert [(r["model"], r["futures"]) for r in fut["rows"]] == [
        ("class_prior", 1),
        ("class_prior", 3),
    ]
    assert fut["rows"][1]["peak_rss_mb"]["mean"] > 0
    assert (tmp_path / "f" / "futures.png").read_bytes()[:8] == PNG
    monkeypatch.setenv("VSG_SIM_CACHE", str(tmp_path / "cache"))
    _run(synthetic_root, tmp_path / "c", "--table", "context", "--models", "class_prior",
         "--strengths", "0,1")  # fmt: skip
    ctx = json.loads((tmp_path / "c" / "context.json").read_text())
    assert [d["strength"] for d in ctx["dose_response"]] == [0.0, 1.0]
    zero = ctx["dose_response"][0]["rows"]
    for v in ("state", "position", "instance"):
        # at s = 0 nothing but the class rates: even the oracle ranks nothing within a class
        assert zero["bayes_oracle"][v]["auroc_within_class"]["mean"] in (None, 0.5)
    assert ctx["factor_worth"][0]["row"] == "activity-blind oracle"
    assert len(ctx["factor_worth"]) == 8
    assert list((tmp_path / "cache").glob("synthetic-v1-seed3-*"))


def test_bad_study_flags(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    for flags in (
        ["--table", "futures", "--futures-list", "0,2"],
        ["--table", "context", "--strengths", "a"],
        ["--table", "expected", "--executor", "ray"],  # the studies run locally
    ):
        rc = experiments.main(["--data", str(synthetic_root), "--out", str(tmp_path), *flags])
        assert rc == 2
        assert capsys.readouterr().err.startswith("error:")


def test_study_rows_come_from_the_chosen_split(synthetic_root: Path) -> None:
    """The studies score on validation unless told otherwise; the rows are that split's
    reference -> rescan pairs, and a set without validation scenes is refused for it."""
    from dataclasses import replace

    from vsg_sim.data import load_dataset
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.learning.dataset import TrainingError
    from vsg_sim.learning.experiments.studies import StudyPlan, load_study_data

    tax = default_taxonomy()
    dataset = load_dataset(synthetic_root, tax)
    val = load_study_data(synthetic_root, dataset, tax)
    test = load_study_data(synthetic_root, dataset, tax, "test")
    assert (val.split, test.split) == ("validation", "test") and StudyPlan().split == "validation"
    assert {k.scene_id for k in val.keys} == {s.scene_id for s in dataset.split("validation")}
    assert {k.scene_id for k in test.keys} == {s.scene_id for s in dataset.split("test")}
    assert all(k.source_id == k.scene_id for k in val.keys)  # reference -> rescan pairs only
    no_val = replace(dataset, scenes=tuple(s for s in dataset.scenes if s.split != "validation"))
    with pytest.raises(TrainingError, match="no validation scenes"):
        load_study_data(synthetic_root, no_val, tax)
    with pytest.raises(ValueError, match=r"StudyPlan\.split"):
        StudyPlan(split="train")
