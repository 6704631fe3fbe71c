"""``python -m vsg_sim.experiments --table real --resume``: the real-data study on the public
files (``../shared``; skipped where absent) killed with SIGKILL at any point (no run finished,
one run, the commit point), the resumed run's table equals an uninterrupted run's (timings and
the command aside); other options are refused naming them.

Real subprocesses, tiny budget: one seed, two folds, one epoch (6 journalled runs: three
models by two folds). Every test here is in ``make test-slow``."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from tests.runtime.kill_points import JOURNAL_POINTS, KillPoint, run_cli, run_killed, without_keys
from vsg_sim.runtime.run_folder import run_dir_name, verify_outputs

pytestmark = pytest.mark.slow

ENTRY = "vsg_sim.cli.experiments:main"
JOB = "study-real"
#: Keys that time the run (anywhere in real.json).
TIMINGS = ("seconds", "peak_rss_mb", "command")


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["--table", "real", "--real-root", str(root), "--out", str(out), "--seeds", "0",
            "--folds", "2", "--epochs", "1", "--patience", "1", "--bootstrap", "20",
            "--no-progress", "--quiet", *extra]  # fmt: skip


def _strip(obj: Any) -> Any:
    return without_keys(obj, TIMINGS)


def _outputs(out: Path) -> tuple[Any, str]:
    """The table; in the markdown the command (its --out and --resume) and the seconds are the
    runs' own."""

    def own(text: str) -> str:
        text = text.replace(str(out), "OUT").replace(" --resume", "")
        return re.sub(r"`; [\d.]+ s\.", "`; S s.", text)

    doc = _strip(json.loads((out / "real.json").read_text()))
    doc["markdown"] = own(doc["markdown"])
    return doc, own((out / "real.md").read_text())


@pytest.fixture(scope="module")
def reference(shared_public: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("real-ref") / "run"
    res = run_cli(ENTRY, _args(shared_public, out))
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize("point", JOURNAL_POINTS, ids=str)
def test_real_study_killed_then_resumed_gives_the_same_table(
    point: KillPoint, reference: Path, shared_public: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(shared_public, out), point)
    assert not (out / "real.json").exists() and (out / run_dir_name(JOB)).is_dir()
    res = run_cli(ENTRY, _args(shared_public, out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _outputs(out) == _outputs(reference)
    manifest = verify_outputs(out, JOB)
    assert {"real.json", "real.md"} <= set(manifest["files"])
    assert not (out / run_dir_name(JOB)).exists()


def test_real_study_resume_with_other_options_is_refused(
    shared_public: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(shared_public, out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, _args(shared_public, out, "--resume", "--epochs", "2"))
    assert res.returncode == 2, res.stderr
    assert "differs in: plan.epochs (1 -> 2)" in res.stderr, res.stderr
