"""``benchmarks/persistence.py --out FILE --resume``: killed with SIGKILL after the journal's
header, after the first (setting, seed) and at the commit point, the resumed run writes the
uninterrupted run's figures (timings and the command aside); other options are refused.

Real subprocesses: 8 places, settings default and none, data seeds 0 and 1 (4 tasks)."""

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

ENTRY = "benchmarks.persistence:main"


def _args(out: Path, *extra: str) -> list[str]:
    return ["--scenes", "8", "--seeds", "0,1", "--resamples", "50", "--out", str(out), *extra]


def _figures(path: Path) -> dict:
    doc = json.loads(path.read_text())
    doc.pop("command")
    for setting in doc["generated"]["settings"].values():
        for row in setting["seeds"].values():
            row.pop("generate_s")
    return doc


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pers-ref") / "persistence.json"
    res = run_cli(ENTRY, _args(out))
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize("point", first_by_default(JOURNAL_POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_figures(
    point: KillPoint, reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "persistence.json"
    run_killed(ENTRY, _args(out), point)
    assert not out.exists()
    res = run_cli(ENTRY, _args(out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _figures(out) == _figures(reference)
    verify_outputs(tmp_path, "persistence")
    assert not (tmp_path / run_dir_name("persistence")).exists()


def test_resume_with_other_options_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "persistence.json"
    run_killed(ENTRY, _args(out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, [*_args(out, "--resume"), "--resamples", "60"])
    assert res.returncode == 2 and "differs in: resamples (50 -> 60)" in res.stderr, res.stderr
