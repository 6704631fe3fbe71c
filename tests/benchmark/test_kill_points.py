"""The benchmark with ``--protocol paper`` killed with SIGKILL at every kind of point (no pair
finished, one pair, the commit point) and resumed: the figures of an uninterrupted run.

Real subprocesses on the 12-scene set, 4 pairs (:mod:`tests.runtime.kill_points`); the
default protocol's kill -9 with a worker pool is ``tests/benchmark/test_resume.py``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.benchmark.run_helpers import figures, small_args
from tests.runtime.kill_points import (
    JOURNAL_POINTS,
    KillPoint,
    first_by_default,
    run_cli,
    run_killed,
)
from vsg_sim.runtime.run_folder import MANIFEST, run_dir_name, verify_outputs

ENTRY = "vsg_sim.cli.benchmark:main"


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return small_args(root, out, "--protocol", "paper", *extra)


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("paper-ref") / "run"
    res = run_cli(ENTRY, _args(synthetic_root, out))
    assert res.returncode == 0, res.stderr
    return json.loads((out / "results.json").read_text())


@pytest.mark.parametrize("point", first_by_default(JOURNAL_POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_figures(
    point: KillPoint, reference: dict, synthetic_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(synthetic_root, out), point)
    assert not (out / "results.json").exists() and not (out / MANIFEST).exists()
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    resumed = json.loads((out / "results.json").read_text())
    assert figures(resumed) == figures(reference)
    verify_outputs(out)
    assert not (out / run_dir_name("benchmark")).exists()


def test_resume_with_another_protocol_is_refused(synthetic_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(synthetic_root, out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, small_args(synthetic_root, out, "--resume"))  # the default protocol
    assert res.returncode == 2 and "differs in: protocol" in res.stderr, res.stderr
