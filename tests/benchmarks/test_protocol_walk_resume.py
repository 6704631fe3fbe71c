"""``benchmarks/protocol_walk.py --resume``: a walk killed with SIGKILL inside its first row,
at that row's commit point, or as its second row starts, resumes to the uninterrupted walk's
tables (timings aside).

Real subprocesses: rows default and paper, 2 pairs, n = 1, on the 12-scene set."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.runtime.kill_points import KillPoint, first_by_default, run_cli, run_killed

ENTRY = "benchmarks.protocol_walk:main"
APPEND = "vsg_sim.runtime.journal:JournalWriter.append"
#: In row default (its first pair journalled), at its commit point, at row paper's header.
POINTS = (
    KillPoint(APPEND, 2, "after"),
    KillPoint("vsg_sim.runtime.run_folder:roll_forward", 1, "before"),
    KillPoint(APPEND, 4, "after"),
)


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["--rows", "default,paper", "--max-pairs", "2", "--n", "1", "--workers", "1",
            "--data", str(root), "--out", str(out), *extra]  # fmt: skip


def _walk(out: Path) -> tuple[list[dict], str]:
    doc = json.loads((out / "walk.json").read_text())
    rows = [{k: v for k, v in r.items() if k != "wall_s"} for r in doc["rows"]]
    return rows, (out / "walk.md").read_text()


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("walk-ref") / "walk"
    res = run_cli(ENTRY, _args(synthetic_root, out))
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize("point", first_by_default(POINTS), ids=str)
def test_a_killed_walk_resumes_to_the_same_tables(
    point: KillPoint, reference: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "walk"
    run_killed(ENTRY, _args(synthetic_root, out), point)
    assert not (out / "walk.json").exists()
    if point == POINTS[0]:  # without --resume a row with a finished pair is not run over
        res = run_cli(ENTRY, _args(synthetic_root, out))
        assert res.returncode == 2 and "--resume continues it" in res.stderr, res.stderr
        assert "Traceback" not in res.stderr
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _walk(out) == _walk(reference)
