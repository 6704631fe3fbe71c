"""``python -m vsg_sim.experiments --resume``: Table I, the studies (``expected``, ``futures``,
``context``: the robustness table) and the tables over data sets (``--data-seeds``) killed
with SIGKILL at any point (no run finished, one run, the commit point), the resumed run's
tables equal an uninterrupted run's (timings and the command aside); other options are
refused naming them.

Real subprocesses on 12-scene sets: one seed, one epoch, two models or two context
strengths or two K values or two data sets (2 to 4 journalled runs each). Table I's and the
context study's first point run in ``make test``, everything else in ``make test-slow``."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from tests.runtime.kill_points import (
    JOURNAL_POINTS,
    KillPoint,
    first_by_default,
    run_cli,
    run_killed,
    without_keys,
)
from vsg_sim.runtime.run_folder import run_dir_name, verify_outputs

ENTRY = "vsg_sim.cli.experiments:main"
JOB = "experiments"
#: Keys that time the run (anywhere in results.json).
TIMINGS = ("seconds", "task_seconds", "workers", "command", "executor")


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["--data", str(root), "--out", str(out), "--seeds", "0", "--epochs", "1",
            "--patience", "1", "--models", "mlp,class_prior", "--tables", "1",
            "--no-progress", "--quiet", *extra]  # fmt: skip


def _strip(obj: Any) -> Any:
    return without_keys(obj, TIMINGS)


def _outputs(out: Path) -> tuple[Any, ...]:
    """The tables; in the markdown the command (its --out and --resume) is the runs' own."""
    doc = _strip(json.loads((out / "results.json").read_text()))
    doc.pop("runs_resumed")
    doc["markdown"] = doc["markdown"].replace(str(out), "OUT").replace(" --resume", "")
    table = _strip(json.loads((out / "table1.json").read_text()))
    return doc, table, (out / "table1.md").read_bytes()


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("exp-ref") / "run"
    res = run_cli(ENTRY, _args(synthetic_root, out))
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize("point", first_by_default(JOURNAL_POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_tables(
    point: KillPoint, reference: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(synthetic_root, out), point)
    assert not (out / "results.json").exists() and (out / run_dir_name(JOB)).is_dir()
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _outputs(out) == _outputs(reference)
    verify_outputs(out, JOB)
    assert not (out / run_dir_name(JOB)).exists()


def test_resume_with_other_options_is_refused(synthetic_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(synthetic_root, out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume", "--epochs", "2"))
    assert res.returncode == 2, res.stderr
    assert "differs in: tasks[*].config.epochs (1 -> 2)" in res.stderr, res.stderr


# --- the context study (the robustness table): the same 3 points ---------------------------
CONTEXT_JOB = "study-context"


def _context_args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["--data", str(root), "--out", str(out), "--seeds", "0", "--epochs", "1",
            "--patience", "1", "--draws", "100", "--bootstrap", "20", "--futures", "2",
            "--table", "context", "--models", "class_prior", "--strengths", "0,1",
            "--no-progress", "--quiet", *extra]  # fmt: skip


def _context_outputs(out: Path) -> tuple[Any, str]:
    """The table; in the markdown the command (its --out and --resume) is the runs' own."""
    own = lambda text: text.replace(str(out), "OUT").replace(" --resume", "")  # noqa: E731
    doc = _strip(json.loads((out / "context.json").read_text()))
    doc["markdown"] = own(doc["markdown"])
    return doc, own((out / "context.md").read_text())


@pytest.fixture(scope="module")
def context_reference(
    synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, dict[str, str]]:
    base = tmp_path_factory.mktemp("ctx-ref")
    env = {"VSG_SIM_CACHE": str(base / "cache")}  # the study's generated sets
    res = run_cli(ENTRY, _context_args(synthetic_root, base / "run"), env=env)
    assert res.returncode == 0, res.stderr
    return base / "run", env


@pytest.mark.parametrize("point", first_by_default(JOURNAL_POINTS), ids=str)
def test_context_study_killed_then_resumed_gives_the_same_table(
    point: KillPoint, context_reference: tuple[Path, dict[str, str]], synthetic_root: Path,
    tmp_path: Path,
) -> None:  # fmt: skip
    reference, env = context_reference
    out = tmp_path / "run"
    run_killed(ENTRY, _context_args(synthetic_root, out), point, env=env)
    assert not (out / "context.json").exists()
    res = run_cli(ENTRY, _context_args(synthetic_root, out, "--resume"), env=env)
    assert res.returncode == 0, res.stderr
    assert _context_outputs(out) == _context_outputs(reference)
    verify_outputs(out, CONTEXT_JOB)
    assert not (out / run_dir_name(CONTEXT_JOB)).exists()


# --- the expected, futures and misspecification studies: 3 points each, in make test-slow ----
#: A study's arguments past the common ones, and the files it writes.
STUDIES = {
    "expected": (["--models", "mlp,class_prior"], ("expected.json", "expected.md")),
    "futures": (
        ["--models", "class_prior", "--futures-list", "1,3"],
        ("futures.json", "futures.md"),
    ),
    "misspecification": (
        ["--train-strengths", "1,2", "--test-strengths", "0,1", "--rate-scales", "2"],
        ("misspecification.json", "misspecification.md"),
    ),
}
#: What a rerun changes in a study's rows besides the timings: which runs came from a journal.
RERUN = ("peak_rss_mb", "journalled")


def _study_args(table: str, root: Path, out: Path, *extra: str) -> list[str]:
    return ["--data", str(root), "--out", str(out), "--seeds", "0", "--epochs", "1",
            "--patience", "1", "--draws", "100", "--bootstrap", "20", "--futures", "2",
            "--table", table, *STUDIES[table][0], "--no-progress", "--quiet", *extra]  # fmt: skip


def _study_outputs(table: str, out: Path) -> tuple[Any, ...]:
    """The JSON without timings and the markdown, both with the command and (futures) the
    train-seconds and peak-RSS columns taken out."""
    own = lambda text: re.sub(  # noqa: E731
        r"\| [\d.]+ \| [\d.]+ \|$",
        "| |",
        text.replace(str(out), "OUT").replace(" --resume", ""),
        flags=re.M,
    )
    doc = _strip(json.loads((out / f"{table}.json").read_text()))
    rows = doc.get("rows") or doc.get("runs") or []
    for row in rows.values() if isinstance(rows, dict) else rows:
        for key in RERUN:
            row.pop(key, None)
    doc["markdown"] = own(doc["markdown"])
    return doc, own((out / f"{table}.md").read_text())


@pytest.fixture(scope="module")
def study_references(
    synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("study-ref")
    for table in STUDIES:
        res = run_cli(ENTRY, _study_args(table, synthetic_root, base / table))
        assert res.returncode == 0, res.stderr
    return {table: base / table for table in STUDIES}


@pytest.mark.slow
@pytest.mark.parametrize("point", JOURNAL_POINTS, ids=str)
@pytest.mark.parametrize("table", list(STUDIES))
def test_study_killed_then_resumed_gives_the_same_table(
    table: str, point: KillPoint, study_references: dict[str, Path], synthetic_root: Path,
    tmp_path: Path,
) -> None:  # fmt: skip
    out, job = tmp_path / "run", f"study-{table}"
    run_killed(ENTRY, _study_args(table, synthetic_root, out), point)
    assert not (out / f"{table}.json").exists() and (out / run_dir_name(job)).is_dir()
    res = run_cli(ENTRY, _study_args(table, synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _study_outputs(table, out) == _study_outputs(table, study_references[table])
    manifest = verify_outputs(out, job)
    assert set(STUDIES[table][1]) <= set(manifest["files"])
    assert not (out / run_dir_name(job)).exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("table", "extra", "differs"),
    [
        ("expected", ["--epochs", "2"], "tasks[*].config.epochs (1 -> 2)"),
        ("futures", ["--futures-list", "1,2"], "tasks[*].config.futures (3 -> 2)"),
        ("misspecification", ["--epochs", "2"], "tasks[*].config.epochs (1 -> 2)"),
    ],
)
def test_study_resume_with_other_options_is_refused(
    table: str, extra: list[str], differs: str, synthetic_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _study_args(table, synthetic_root, out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, _study_args(table, synthetic_root, out, "--resume", *extra))
    assert res.returncode == 2, res.stderr
    assert f"differs in: {differs}" in res.stderr, res.stderr


# --- the tables over data sets (--data-seeds): the same 3 points, in make test-slow ---------
REPLICATED_JOB = "experiments-replicated"


@pytest.fixture(scope="module")
def small_default_sets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """A private cache (the subprocesses' environment) where the default set of data seeds 0
    and 1 is a 12-scene stand-in, generated beforehand."""
    from vsg_sim.synth import SynthConfig, cache, write_synthetic

    base = tmp_path_factory.mktemp("replicated-cache")
    for seed in (0, 1):
        write_synthetic(base / f"synthetic-v1-seed{seed}", SynthConfig(num_scenes=12, seed=seed))
    return {cache.CACHE_ENV: str(base)}


def _replicated_args(out: Path, *extra: str) -> list[str]:
    return ["--data-seeds", "0,1", "--out", str(out), "--seeds", "0", "--epochs", "1",
            "--patience", "1", "--tables", "1", "--models", "mlp,class_prior", "--no-progress",
            "--quiet", *extra]  # fmt: skip


def _replicated_outputs(out: Path) -> tuple[Any, str]:
    own = lambda text: text.replace(str(out), "OUT").replace(" --resume", "")  # noqa: E731
    doc = _strip(json.loads((out / "replication.json").read_text()))
    doc.pop("runs_resumed")
    doc["markdown"] = own(doc["markdown"])
    return doc, own((out / "replication.md").read_text())


@pytest.fixture(scope="module")
def replicated_reference(
    small_default_sets: dict[str, str], tmp_path_factory: pytest.TempPathFactory
) -> Path:
    out = tmp_path_factory.mktemp("replicated-ref") / "run"
    res = run_cli(ENTRY, _replicated_args(out), env=small_default_sets)
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.slow
@pytest.mark.parametrize("point", JOURNAL_POINTS, ids=str)
def test_data_seeds_killed_then_resumed_gives_the_same_tables(
    point: KillPoint, replicated_reference: Path, small_default_sets: dict[str, str],
    tmp_path: Path,
) -> None:  # fmt: skip
    out, env = tmp_path / "run", small_default_sets
    run_killed(ENTRY, _replicated_args(out), point, env=env)
    assert not (out / "replication.json").exists() and (out / run_dir_name(REPLICATED_JOB)).is_dir()
    res = run_cli(ENTRY, _replicated_args(out, "--resume"), env=env)
    assert res.returncode == 0, res.stderr
    assert _replicated_outputs(out) == _replicated_outputs(replicated_reference)
    manifest = verify_outputs(out, REPLICATED_JOB)
    assert {"replication.json", "replication.md"} <= set(manifest["files"])
    assert not (out / run_dir_name(REPLICATED_JOB)).exists()


@pytest.mark.slow
def test_data_seeds_resume_with_other_options_is_refused(
    small_default_sets: dict[str, str], tmp_path: Path
) -> None:
    out, env = tmp_path / "run", small_default_sets
    run_killed(ENTRY, _replicated_args(out), JOURNAL_POINTS[1], env=env)
    res = run_cli(ENTRY, _replicated_args(out, "--resume", "--epochs", "2"), env=env)
    assert res.returncode == 2, res.stderr
    assert "differs in: tasks[*].config.epochs (1 -> 2)" in res.stderr, res.stderr
