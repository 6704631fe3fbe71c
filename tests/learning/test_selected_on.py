"""Split discipline: every results document says where its choices were made (``selected_on``).

* Documents written by the current code (a study, the paper's tables, ``evaluate --json``,
  ``benchmarks/learning_variants.py --json``, ``train``'s ``<out>.json``, the benchmark's
  ``results.json``), each at a tiny budget: ``selected_on`` is ``"validation"`` or ``"none"``,
  never ``"test"``; the studies and the variants also record the split they scored and their
  candidates, and score on validation unless told otherwise.
* Every committed results JSON under ``benchmarks/results/``: one without ``selected_on``
  predates the field and is listed as an expected failure naming the file (the lead
  regenerates them), not passed silently; one with ``selected_on: "test"`` fails.
* The training setting of the studies and the shipped model was chosen on test before issue 20
  (:data:`vsg_sim.learning.selection.DEFAULT_SETTING_SELECTED_ON`): an expected failure until
  it is re-selected on validation.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.packaging.project import REPO
from vsg_sim.learning.selection import DEFAULT_SETTING_SELECTED_ON, SELECTED_ON

RESULTS = REPO / "benchmarks" / "results"


def _committed_results() -> list[Path]:
    """The committed results documents under benchmarks/results/: every JSON file git tracks
    there (journals, run manifests and trained policies' cards are ignored by git: not results;
    without git, the same filter by name)."""
    import subprocess

    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--", "*.json"],
            cwd=RESULTS,
            capture_output=True,
            check=True,
            timeout=30,
        ).stdout.split(b"\0")
        return sorted(RESULTS / p.decode() for p in listed if p)
    except (OSError, subprocess.SubprocessError):
        return sorted(
            p
            for p in RESULTS.rglob("*.json")
            if not p.name.endswith("manifest.json")
            and p.name != "policy.json"
            and not any(part.startswith(".") for part in p.relative_to(RESULTS).parts)
        )


#: Committed on purpose as they were: the default run before issue 19, kept to compare with.
#: Records of the code before a change (they cannot be regenerated with today's code).
ARCHIVED = {"before_issue19/results.json", "env_memory/env_memory_before_fix.json"}
COMMITTED = [p for p in _committed_results() if str(p.relative_to(RESULTS)) not in ARCHIVED]
FAST = ["--seeds", "0", "--epochs", "1", "--patience", "1", "--no-progress", "--quiet"]


def _check(doc: dict[str, Any], where: str) -> None:
    assert doc.get("selected_on") in SELECTED_ON, f"{where}: selected_on {doc.get('selected_on')!r}"
    assert doc.get("selected_on") != "test", where


def _records(doc: Any) -> list[dict[str, Any]]:
    """The documents of a committed file: the object, or every object of a list."""
    if isinstance(doc, dict):
        return [doc]
    if isinstance(doc, list):
        return [d for d in doc if isinstance(d, dict)]
    return []


@pytest.mark.parametrize("path", COMMITTED, ids=[str(p.relative_to(RESULTS)) for p in COMMITTED])
def test_committed_results_record_selected_on(path: Path) -> None:
    docs = _records(json.loads(path.read_text()))
    assert docs, f"{path}: no results document"
    chosen = [d.get("selected_on") for d in docs]
    assert "test" not in chosen, f"{path}: a choice made on the test split"
    if any(c is None for c in chosen):
        pytest.xfail(
            f"{path.relative_to(REPO)} predates selected_on (issue 20): regenerate it with the "
            "command that wrote it"
        )
    for d in docs:
        _check(d, str(path))


def test_default_setting_was_selected_on_validation() -> None:
    """The training setting of the studies and of the shipped model was re-selected on
    validation, and the shipped card says so with the candidates' validation figures."""
    import json

    from vsg_sim.data.assets import ASSETS_DIR

    assert DEFAULT_SETTING_SELECTED_ON == "validation"
    card = json.loads((ASSETS_DIR / "models" / "deltavsg_default.pt.json").read_text())
    assert card["selected_on"] == card["setting_selected_on"] == "validation"
    figures = card["setting_reselection"]["candidates"]["futures"]
    assert {c["futures"] for c in figures} == {1, 2, 4, 8, 16, 64}
    best = max(figures, key=lambda c: c["mean_expected_auroc"])
    assert best["futures"] == card["config"]["futures"] == 64


def test_study_and_tables_record_split_and_selection(synthetic_root: Path, tmp_path: Path) -> None:
    from vsg_sim.cli import experiments

    base = ["--data", str(synthetic_root), "--out", str(tmp_path), *FAST]
    study = ["--table", "expected", "--models", "class_prior", "--draws", "50", "--bootstrap", "10"]
    assert experiments.main([*base, *study]) == 0
    doc = json.loads((tmp_path / "expected.json").read_text())
    _check(doc, "expected.json")
    assert doc["split"] == "validation"  # a study compares: validation unless told otherwise
    assert set(doc["candidates"]) == set(doc["rows"]) and "class_prior" in doc["candidates"]
    assert doc["setting_selected_on"] == DEFAULT_SETTING_SELECTED_ON
    assert "validation" in (tmp_path / "expected.md").read_text().splitlines()[0]
    assert experiments.main([*base, "--tables", "1", "--models", "class_prior"]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    _check(results, "results.json")
    assert results["split"] == "test"  # the paper's tables, as the paper
    for row in results["tables"]["table1"]["rows"]:
        assert row["selected_on"] == "validation" and "thresholds" in row["selection"], row
    table1 = json.loads((tmp_path / "table1.json").read_text())
    _check(table1, "table1.json")


def test_futures_study_on_test_says_so(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vsg_sim.cli import experiments

    argv = ["--data", str(synthetic_root), "--out", str(tmp_path), *FAST, "--table", "futures"]
    argv += ["--models", "class_prior", "--futures-list", "1,2", "--draws", "50", "--split", "test"]
    assert experiments.main(argv) == 0
    assert "TEST split, which is for the final row only" in capsys.readouterr().err
    doc = json.loads((tmp_path / "futures.json").read_text())
    _check(doc, "futures.json")
    assert doc["split"] == "test"
    assert doc["candidates"] == ["class_prior K=1", "class_prior K=2"]
    assert doc["best"]["class_prior"]["futures"] in (1, 2)


def test_train_evaluate_and_variants_record_selected_on(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tests.benchmarks.test_scripts import run_main
    from vsg_sim.cli import evaluate, train

    ck = tmp_path / "m.pt"
    argv = ["--data", str(synthetic_root), "--model", "mlp", "--epochs", "1", "--patience", "1"]
    assert train.main([*argv, "--no-progress", "--quiet", "--out", str(ck)]) == 0
    card = json.loads(ck.with_name("m.pt.json").read_text())
    _check(card, "train card")
    assert card["selection"]["epoch"].startswith("validation")
    assert card["setting_selected_on"] == "none"  # the flags, not a selected setting
    assert card["data_index_sha256"] and card["data_seed"] is None
    capsys.readouterr()
    ev = ["--checkpoint", str(ck), "--data", str(synthetic_root), "--json", "--draws", "20"]
    assert evaluate.main([*ev, "--bootstrap", "10"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    _check(doc, "evaluate --json")
    assert doc["split"] == "test" and "final row only" in captured.err
    assert doc["checkpoint_selection"]["selection"] == card["selection"]
    out = tmp_path / "variants.json"
    lv = ["--variants", "default", "--epochs", "1", "--data", synthetic_root, "--json", out]
    assert run_main("learning_variants", *lv) == 0
    variants = json.loads(out.read_text())
    _check(variants, "learning_variants --json")
    assert variants["split"] == "validation" and variants["candidates"] == ["default"]


def test_benchmark_results_record_selected_on(synthetic_root: Path, tmp_path: Path) -> None:
    from vsg_sim.benchmark import BenchmarkConfig, run_benchmark

    config = BenchmarkConfig(
        data=synthetic_root,
        planners=("coverage", "vsg", "oracle"),
        n_values=(1,),
        max_pairs=1,
        record_pairs=0,
        out=tmp_path,
    )
    run_benchmark(config, progress=False)
    doc = json.loads((tmp_path / "results.json").read_text())
    _check(doc, "results.json")
    assert doc["selected_on"] == "none" and doc["split"] == "test"
    # the shipped model's card records its choices (the setting's re-selection pending)
    assert doc["model_selection"]["selected_on"] == "validation"
    assert doc["model_selection"]["setting_selected_on"] == DEFAULT_SETTING_SELECTED_ON
