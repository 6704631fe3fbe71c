"""Smoke tests of ``python -m vsg_sim.experiments`` on the tiny synthetic set."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from vsg_sim.cli import experiments, experiments_args
from vsg_sim.learning.embedding import TAU_PERCENTILES, VARIABILITIES
from vsg_sim.learning.experiments import QUICK_EPOCHS, QUICK_SKIP, TABLE1_MODELS

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick_run(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("experiments") / "out"
    rc = experiments.main(
        [
            "--data",
            str(synthetic_root),
            "--out",
            str(out),
            "--seeds",
            "0",
            "--epochs",
            "1",
            "--patience",
            "1",
            "--models",
            "mlp,class_prior",
            "--no-progress",
            "--quiet",
        ]
    )
    assert rc == 0
    return out


def _check_cell(cell: dict) -> None:
    assert set(cell) >= {"mean", "std", "n", "values"}
    assert cell["mean"] is None or 0.0 <= cell["mean"] <= 1.0
    if cell["mean"] is not None:
        assert cell["std"] == pytest.approx(0.0)  # one seed


def test_tables_structure(quick_run: Path) -> None:
    expected_rows = {
        "table1": ["mlp", "class_prior", "bayes_oracle"],
        "table2": [f"tau p{p:g}" for p in TAU_PERCENTILES],
        "table3": ["full", "nyu40", "rio27", "eigen13"],
        "table4": ["binary", "pca120", "pca48"],
    }
    for key, labels in expected_rows.items():
        tj = json.loads((quick_run / f"{key}.json").read_text())
        assert tj["key"] == key
        assert tj["seeds"] == [0]
        assert tj["variabilities"] == list(VARIABILITIES)
        assert tj["columns"] == ["accuracy@thr", "f1@thr", "auroc"]
        assert [r["label"] for r in tj["rows"]] == labels
        for row in tj["rows"]:
            assert row["metrics"] is not None, row["label"]
            for v in VARIABILITIES:
                for col in tj["columns"]:
                    _check_cell(row["metrics"][v][col])
        md = (quick_run / f"{key}.md").read_text()
        lines = [ln for ln in md.splitlines() if ln.startswith("| ")]
        header = lines[0].strip("| ").split(" | ")
        assert header[0] == "row" and len(header) == 1 + 3 * len(tj["columns"])
        body = [ln.split(" | ")[0].strip("| ") for ln in lines[1:] if not ln.startswith("|---")]
        assert body[: len(labels)] == labels
    t1 = json.loads((quick_run / "table1.json").read_text())
    # the oracle is the upper bound on the reference pairs
    assert [r["label"] for r in t1["reference_rows"]] == ["mlp", "class_prior", "bayes_oracle"]
    # Table II resolves five different tau values, increasing with the percentile
    t2 = json.loads((quick_run / "table2.json").read_text())
    taus = [r["tau_m"]["mean"] for r in t2["rows"]]
    assert taus == sorted(taus) and taus[0] < taus[-1]
    results = json.loads((quick_run / "results.json").read_text())
    assert results["seeds"] == [0] and not results["quick"]
    # default DeltaVSG is shared by Tables II-IV: 2 + 5 + 3 + 2 distinct configs
    assert results["distinct_configs"] == 12
    assert "Table I" in (quick_run / "tables.md").read_text()
    for png in ("pr_curves.png", "reliability.png"):
        data = (quick_run / png).read_bytes()
        assert data[:8] == PNG_SIGNATURE and len(data) > 1000


def test_unknown_model_lists_known(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = experiments.main(
        ["--data", str(synthetic_root), "--out", str(tmp_path), "--models", "gnn"]
    )
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and len(err.splitlines()) == 1
    assert "deltavsg" in err and "class_prior" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_out(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        rc = experiments.main(["--data", str(synthetic_root), "--out", str(locked / "x")])
    finally:
        locked.chmod(0o700)
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and len(err.splitlines()) == 1


def test_out_is_a_file(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "sub"):  # a file, and a folder below a file: neither can be created
        rc = experiments.main(["--data", str(synthetic_root), "--out", str(out)])
        assert rc == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error:") and str(out) in err and len(err.splitlines()) == 1
    assert not (tmp_path / "file.md").exists()


@pytest.mark.parametrize("flag,value", [("--seeds", "0,a"), ("--tables", "5"), ("--seeds", "1,1")])
def test_bad_values(
    synthetic_root: Path, tmp_path: Path, flag: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = experiments.main(["--data", str(synthetic_root), "--out", str(tmp_path), flag, value])
    assert rc == 2
    assert capsys.readouterr().err.startswith("error:")


def test_quick_plan() -> None:
    args = experiments.build_parser().parse_args(["--quick", "--out", "x"])
    plan = experiments_args.plan_from_args(args)
    assert plan.seeds == (0,) and plan.quick
    assert plan.epochs == QUICK_EPOCHS
    assert set(plan.skipped) == set(QUICK_SKIP)
    assert set(plan.models) | set(plan.skipped) == set(TABLE1_MODELS)


def test_an_interrupted_run_resumes_to_the_same_tables(
    quick_run: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    """The paper's tables on the runtime: a run with part of its journal refuses to start
    over, ``--resume`` trains only the missing runs and writes the same tables as one set."""
    from vsg_sim.runtime import verify_outputs
    from vsg_sim.runtime.journal import read_journal

    committed = read_journal(quick_run / "experiments.journal.jsonl", "experiments")
    assert len(committed.records) == len(committed.tasks) > 1
    live = tmp_path / "out" / ".experiments-run"
    live.mkdir(parents=True)
    lines = (quick_run / "experiments.journal.jsonl").read_bytes().splitlines(keepends=True)
    (live / "experiments.journal.jsonl").write_bytes(b"".join(lines[:2]) + lines[2][:30])
    args = ["--data", str(synthetic_root), "--out", str(tmp_path / "out"), "--seeds", "0"]
    args += ["--epochs", "1", "--patience", "1", "--models", "mlp,class_prior"]
    args += ["--no-progress", "--quiet"]
    assert experiments.main(args) == 2  # would mix two runs
    assert experiments.main([*args, "--seeds", "1", "--resume"]) == 2  # other options
    assert experiments.main([*args, "--resume"]) == 0
    got = json.loads((tmp_path / "out" / "results.json").read_text())
    want = json.loads((quick_run / "results.json").read_text())
    assert got["runs_resumed"] == 1 and want["runs_resumed"] == 0
    assert _strip_seconds(got["tables"]) == _strip_seconds(want["tables"])
    verify_outputs(tmp_path / "out", "experiments")
    assert not live.exists()


def _strip_seconds(obj):  # type: ignore[no-untyped-def]
    if isinstance(obj, dict):
        return {k: _strip_seconds(v) for k, v in obj.items() if k != "seconds"}
    if isinstance(obj, list):
        return [_strip_seconds(v) for v in obj]
    return obj


def test_auroc_intervals_resample_scenes() -> None:
    """The runs' 95% scene-bootstrap interval of the AUROC: around the AUROC, inside [0, 1],
    undefined with one scene; seeded."""
    import numpy as np

    from vsg_sim.learning.dataset import PairKey
    from vsg_sim.learning.experiments.runs import _bootstrap_auroc, auroc_intervals
    from vsg_sim.learning.metrics import Predictions, auroc

    rng = np.random.default_rng(0)
    graphs = 12
    rows = np.repeat(np.arange(graphs), 20)
    y = rng.random((len(rows), 3)) < 0.3
    prob = np.clip(0.3 * y + 0.7 * rng.random((len(rows), 3)), 0, 1)
    preds = Predictions(prob, y, np.ones_like(y), rows)
    keys = [PairKey(f"scene{g // 2}", f"scene{g // 2}", f"r{g}") for g in range(graphs)]
    iv = auroc_intervals(preds, keys, replicates=300)
    for k, v in enumerate(VARIABILITIES):
        low, high = iv[v]
        assert low is not None and high is not None
        assert 0.0 <= low < auroc(y[:, k], prob[:, k]) < high <= 1.0
    assert auroc_intervals(preds, keys, replicates=300) == iv
    one = [PairKey("s", "s", f"r{g}") for g in range(graphs)]
    assert auroc_intervals(preds, one)["state"] == [None, None]
    # a replicate is the AUROC of the data with every scene repeated as often as it was drawn
    scenes = rows // 2
    w = np.array([[1.0] * 6, [2.0, 0.0, 1.0, 3.0, 0.0, 0.0]])
    got = _bootstrap_auroc(prob[:, 0], y[:, 0].astype(float), scenes, 6, w)
    repeat = np.repeat(np.arange(len(rows)), w[1][scenes].astype(int))
    assert got[0] == pytest.approx(auroc(y[:, 0], prob[:, 0]))
    assert got[1] == pytest.approx(auroc(y[repeat, 0], prob[repeat, 0]))


def test_rows_record_selection_and_intervals(quick_run: Path) -> None:
    t1 = json.loads((quick_run / "table1.json").read_text())
    assert t1["split"] == "test" and t1["selected_on"] == "validation"
    for row in t1["rows"]:
        assert row["selected_on"] == "validation"
        if row["label"] != "bayes_oracle":
            assert len(row["auroc_ci95"]) == 1 and set(row["auroc_ci95"][0]) == set(VARIABILITIES)
    assert "epoch" in t1["rows"][0]["selection"]  # mlp: trained, early-stopped on validation
