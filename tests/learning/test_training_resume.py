"""``python -m vsg_sim.train --resume``: killed with SIGKILL at any point, the resumed run's
checkpoint equals an uninterrupted run's (timings aside); other options are refused.

Real subprocesses on the 12-scene set, 2 epochs; each kill point is exact
(:mod:`tests.runtime.kill_points`)."""

from __future__ import annotations

import io
import json
import signal
from pathlib import Path

import pytest
import torch

from tests.runtime.kill_points import (
    KillPoint,
    first_by_default,
    run_cli,
    run_full_disk,
    run_killed,
)

ENTRY = "vsg_sim.cli.train:main"
PROGRESS = "vsg_sim.learning.training_progress:atomic_write_bytes"
#: Every point a run can die at: after epoch 1 is saved, in epoch 2 before its save, after
#: the last epoch's save (before calibration), after the checkpoint (before its .json).
POINTS = (
    KillPoint(PROGRESS, 1, "after"),
    KillPoint(PROGRESS, 2, "before"),
    KillPoint(PROGRESS, 2, "after"),
    KillPoint("vsg_sim.learning.checkpoint:atomic_write_bytes", 1, "after"),
)


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["--data", str(root), "--out", str(out), "--epochs", "2", "--patience", "5",
            "--no-progress", "--quiet", *extra]  # fmt: skip


def _without_timings(path: Path) -> bytes:
    """The checkpoint's bytes with its timings set to 0 (``torch.save`` of the same data is
    the same bytes)."""
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    meta = ckpt["metadata"]
    meta["seconds"] = 0.0
    meta["command"] = meta["command"].replace(str(path), "OUT")  # the runs' --out differ
    meta["history"] = [{**r, "seconds": 0.0} for r in meta["history"]]
    buf = io.BytesIO()
    torch.save(ckpt, buf)
    return buf.getvalue()


def _same_checkpoint(a: Path, b: Path) -> None:
    assert _without_timings(a) == _without_timings(b)
    ja, jb = (json.loads(p.with_name(p.name + ".json").read_text()) for p in (a, b))
    for j in (ja, jb):
        for k in ("load_seconds", "train_seconds", "checkpoint", "checkpoint_bytes"):
            j.pop(k)
    assert ja == jb
    splits = lambda p: p.with_name(p.name + ".splits.txt").read_bytes()  # noqa: E731
    assert splits(a) == splits(b)


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("train-ref") / "model.pt"
    res = run_cli(ENTRY, _args(synthetic_root, out))
    assert res.returncode == 0, res.stderr
    assert not (out.parent / "model.pt.progress.pt").exists()  # removed once written
    return out


@pytest.mark.parametrize("point", first_by_default(POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_checkpoint(
    point: KillPoint, reference: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "model.pt"
    run_killed(ENTRY, _args(synthetic_root, out), point)
    progress = tmp_path / "model.pt.progress.pt"
    assert progress.exists()  # every point is after the first epoch was saved
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    _same_checkpoint(out, reference)
    assert not progress.exists() and not list(tmp_path.glob(".*.tmp"))


def test_resume_with_other_options_is_refused(synthetic_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "model.pt"
    run_killed(ENTRY, _args(synthetic_root, out), POINTS[0])
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume", "--lr", "0.01"))
    assert res.returncode == 2
    assert "differs in: lr (0.003 -> 0.01)" in res.stderr, res.stderr
    res = run_cli(ENTRY, _args(synthetic_root, out))  # a new run over the interrupted one
    assert res.returncode == 2 and "--resume continues it, --restart discards it" in res.stderr
    res = run_cli(ENTRY, _args(synthetic_root, tmp_path / "other.pt", "--resume"))
    assert res.returncode == 2 and "nothing to resume" in res.stderr
    res = run_cli(ENTRY, _args(synthetic_root, out, "--restart"))
    assert res.returncode == 0, res.stderr


CHECK = f"""
import io, sys, torch
from pathlib import Path
mnt = Path(sys.argv[1])
{__import__("inspect").getsource(_without_timings)}
print("SAME" if _without_timings(mnt / "run" / "model.pt") == _without_timings(mnt / "ref" / "model.pt") else "DIFFERENT")
"""


@pytest.mark.slow
def test_full_disk_is_an_error_naming_the_file_then_resume(
    synthetic_root: Path, tmp_path: Path
) -> None:
    """A real full tmpfs: room for the first epoch's progress (6 MB) but not for the second's
    beside it: exit 2 naming the file, epoch 1 kept; with room again --resume finishes with
    the uninterrupted run's checkpoint."""
    args = _args(synthetic_root, Path("{OUT}") / "model.pt")
    out = run_full_disk(ENTRY, args, 32, 9_000_000, tmp_path / "mnt", CHECK)
    first = next(line for line in out.splitlines() if line.startswith("FIRST"))
    assert first.startswith("FIRST 2 error: ") and "model.pt.progress.pt: cannot write" in first
    assert "No space left" in first, first
    assert "LEFT ['model.pt.progress.pt']" in out, out
    assert "RESUMED 0" in out and "REFERENCE 0" in out and "SAME" in out, out


@pytest.mark.parametrize("signum", (signal.SIGTERM, signal.SIGINT), ids=("SIGTERM", "SIGINT"))
def test_a_signal_stops_cleanly_and_resume_gives_the_same_checkpoint(
    signum: int, reference: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    """SIGTERM / SIGINT after the first epoch: exit 143 / 130 with one line saying what is
    kept and how to continue, no traceback; --resume gives the uninterrupted checkpoint."""
    out = tmp_path / "model.pt"
    res = run_killed(ENTRY, _args(synthetic_root, out), KillPoint(PROGRESS, 1, "after", signum))
    assert res.returncode == 128 + signum, res.stderr
    assert f"interrupted by {signal.Signals(signum).name}: the run after its last finished " \
        "epoch is kept in" in res.stderr and "--resume to continue" in res.stderr  # fmt: skip
    assert "Traceback" not in res.stderr and not out.exists()
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    _same_checkpoint(out, reference)
