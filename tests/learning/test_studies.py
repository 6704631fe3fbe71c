"""Smoke tests of ``experiments --table expected|futures|context`` on the tiny synthetic set."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vsg_sim.cli import experiments

PNG = b"\x89PNG\r\n\x1a\n"
FAST = ["--seeds", "0", "--epochs", "1", "--patience", "1", "--draws", "100", "--bootstrap", "20"]
FAST += ["--futures", "2", "--no-progress", "--quiet"]


def _run(root: Path, out: Path, *extra: str) -> None:
    assert experiments.main(["--data", str(root), "--out", str(out), *FAST, *extra]) == 0


def test_expected_table(synthetic_root: Path, tmp_path: Path) -> None:
    journal = tmp_path / "journal"
    _run(synthetic_root, tmp_path / "a", "--table", "expected", "--models", "mlp,class_prior",
         "--journal", str(journal))  # fmt: skip
    res = json.loads((tmp_path / "a" / "expected.json").read_text())
    assert set(res["rows"]) == {
        "mlp", "class_prior", "ideal_class_prior", "activity_blind_oracle", "bayes_oracle"
    }  # fmt: skip
    assert list(res["differences"]) == ["mlp - class_prior"]
    for v in ("state", "position", "instance"):
        oracle, prior = res["rows"]["bayes_oracle"][v], res["rows"]["class_prior"][v]
        assert oracle["brier"]["mean"] <= prior["brier"]["mean"]
        assert prior["auroc_within_class"]["mean"] in (None, 0.5)
    assert (tmp_path / "a" / "expected.png").read_bytes()[:8] == PNG
    assert "| mlp - class_prior |" in (tmp_path / "a" / "expected.md").read_text()
    assert len(list(journal.glob("*.npz"))) == 2
    # a rerun reads the journal and gives the same numbers
    _run(synthetic_root, tmp_path / "b", "--table", "expected", "--models", "mlp,class_prior",
         "--journal", str(journal))  # fmt: skip
    again = json.loads((tmp_path / "b" / "expected.json").read_text())
    assert again["rows"] == res["rows"]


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
