"""``benchmarks/long_term_table.py --out DIR --resume``: killed with SIGKILL after the journal's
header, after the first (habit spread, data seed) setting and at the commit point, the resumed
run writes the uninterrupted run's tables (timings and the command aside).

Real subprocesses: 30 places, 3 visits, two habit spreads, ``--quick`` (one data seed)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.runtime.kill_points import (
    JOURNAL_POINTS,
    KillPoint,
    first_by_default,
    run_cli,
    run_killed,
)
from vsg_sim.runtime.run_folder import run_dir_name, verify_outputs

ENTRY = "benchmarks.long_term_table:main"  # a namespace package from the checkout
JOB = "long-term-table"


def _args(out: Path, *extra: str) -> list[str]:
    return ["--quick", "--scenes", "30", "--habit-spreads", "0,1", "--visits", "3",
            "--out", str(out), *extra]  # fmt: skip


def _tables(out: Path) -> tuple[dict, bytes]:
    doc = json.loads((out / "prediction_by_visit.json").read_text())
    for key in ("seconds", "peak_rss_mb", "command"):
        doc.pop(key)
    return doc, (out / "prediction_by_visit.md").read_bytes()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ltt-ref") / "run"
    res = run_cli(ENTRY, _args(out))
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize("point", first_by_default(JOURNAL_POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_tables(
    point: KillPoint, reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(out), point)
    assert not (out / "prediction_by_visit.json").exists()
    res = run_cli(ENTRY, _args(out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _tables(out) == _tables(reference)
    verify_outputs(out, JOB)
    assert not (out / run_dir_name(JOB)).exists()


def test_resume_with_other_options_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, [*_args(out, "--resume"), "--visits", "4"])
    assert res.returncode == 2 and "differs in: visits (3 -> 4)" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    res = run_cli(ENTRY, _args(out))
    assert res.returncode == 2 and "--resume continues it, --restart discards it" in res.stderr
