"""``vsg-sim rl train --resume``: killed with SIGKILL at any point, the resumed run's policy
equals an uninterrupted run's bit for bit; other options are refused.

Real subprocesses, 256 steps on the 12-scene set, a rollout of 32 steps, a checkpoint every
64 (at 64, 128 and 192 steps); each kill point is exact (:mod:`tests.runtime.kill_points`)."""

from __future__ import annotations

import json
import signal
import zipfile
from pathlib import Path

import pytest

from tests.runtime.kill_points import (
    KillPoint,
    first_by_default,
    run_cli,
    run_full_disk,
    run_killed,
)

pytest.importorskip("sb3_contrib")

ENTRY = "vsg_sim.cli.rl:main"
SAVE = "vsg_sim.rl.train_progress:atomic_write_bytes"
#: After the first checkpoint, while writing the second, after the last (192 steps), and
#: after the policy files (before the progress file is removed).
POINTS = (
    KillPoint(SAVE, 1, "after"),
    KillPoint(SAVE, 2, "before"),
    KillPoint(SAVE, 3, "after"),
    KillPoint("vsg_sim.rl.training:atomic_write_text", 1, "after"),
)


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["train", "--out", str(out), "--timesteps", "256", "--n-envs", "1", "--split",
            "train", "--dataset", str(root), "--n-steps", "32", "--batch-size", "32",
            "--n-epochs", "2", "--checkpoint-every", "64", "--no-progress", *extra]  # fmt: skip


def _same_policy(a: Path, b: Path) -> None:
    assert (a / "policy.pt").read_bytes() == (b / "policy.pt").read_bytes()
    card = lambda p: {k: v for k, v in json.loads((p / "policy.json").read_text()).items()  # noqa: E731
                      if k != "wall_s"}  # fmt: skip
    assert card(a) == card(b)
    with zipfile.ZipFile(a / "model.zip") as za, zipfile.ZipFile(b / "model.zip") as zb:
        for name in ("policy.pth", "policy.optimizer.pth", "pytorch_variables.pth"):
            assert za.read(name) == zb.read(name), name


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ppo-ref")
    res = run_cli(ENTRY, _args(synthetic_root, out))
    assert res.returncode == 0, res.stderr
    assert not (out / "train.progress.pkl").exists()
    return out


@pytest.mark.parametrize("point", first_by_default(POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_policy(
    point: KillPoint, reference: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "ppo"
    run_killed(ENTRY, _args(synthetic_root, out), point)
    assert (out / "train.progress.pkl").exists()
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    _same_policy(out, reference)
    assert not (out / "train.progress.pkl").exists() and not list(out.glob(".*.tmp"))


def test_resume_with_other_options_is_refused(synthetic_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "ppo"
    run_killed(ENTRY, _args(synthetic_root, out), POINTS[0])
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume", "--seed", "1"))
    assert res.returncode == 2 and "differs in: seed (0 -> 1)" in res.stderr, res.stderr
    res = run_cli(ENTRY, _args(synthetic_root, out))
    assert res.returncode == 2 and "--resume continues it, --restart discards it" in res.stderr
    res = run_cli(ENTRY, _args(synthetic_root, tmp_path / "other", "--resume"))
    assert res.returncode == 2 and "nothing to resume" in res.stderr


@pytest.mark.slow  # two worker processes: ~18 s (make test-slow)
def test_subprocess_envs_resume_to_the_same_policy(synthetic_root: Path, tmp_path: Path) -> None:
    """Two envs in spawned workers: each worker's env is restored in that worker."""
    vec = ("--n-envs", "2", "--vec", "subproc", "--n-steps", "16")
    ref, out = tmp_path / "ref", tmp_path / "ppo"
    assert run_cli(ENTRY, _args(synthetic_root, ref, *vec)).returncode == 0
    run_killed(ENTRY, _args(synthetic_root, out, *vec), KillPoint(SAVE, 2, "after"))
    res = run_cli(ENTRY, _args(synthetic_root, out, *vec, "--resume"))
    assert res.returncode == 0, res.stderr
    _same_policy(out, ref)


CHECK = """
import sys
from pathlib import Path
mnt = Path(sys.argv[1])
same = (mnt / "run" / "policy.pt").read_bytes() == (mnt / "ref" / "policy.pt").read_bytes()
print("SAME" if same else "DIFFERENT")
"""


@pytest.mark.slow
def test_full_disk_is_an_error_naming_the_file_then_resume(
    synthetic_root: Path, tmp_path: Path
) -> None:
    """A real full tmpfs: room for the first checkpoint (14 MB) but not for the second beside
    it: exit 2 naming the file, the first kept; with room again --resume finishes with the
    uninterrupted run's policy."""
    args = _args(synthetic_root, Path("{OUT}"))
    out = run_full_disk(ENTRY, args, 64, 20_000_000, tmp_path / "mnt", CHECK)
    first = next(line for line in out.splitlines() if line.startswith("FIRST"))
    assert first.startswith("FIRST 2 error: ") and "train.progress.pkl: cannot write" in first
    assert "No space left" in first, first
    assert "LEFT ['train.progress.pkl']" in out, out
    assert "RESUMED 0" in out and "REFERENCE 0" in out and "SAME" in out, out


def _seeds_args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["seeds", "--seeds", "1,2", "--timesteps", "256", "--n-envs", "1", "--dataset",
            str(root), "--train-split", "train", "--evaluations", "1,3,30000", "--planners",
            "coverage", "--out", str(out), "--checkpoint-every", "128", "--no-progress",
            *extra]  # fmt: skip


@pytest.mark.parametrize(
    "point",
    (  # in seed 1; in seed 2 (make test-slow)
        pytest.param(KillPoint(SAVE, 1, "after"), id="in-seed-1"),
        pytest.param(KillPoint(SAVE, 2, "after"), id="in-seed-2", marks=pytest.mark.slow),
    ),
)
def test_rl_seeds_continue_a_seed_killed_mid_training(
    point: KillPoint, synthetic_root: Path, tmp_path: Path
) -> None:
    """``rl seeds``: a seed killed mid-training continues from its checkpoint on --resume;
    the seeds' policies and the summary are the uninterrupted run's."""
    ref, out = tmp_path / "ref", tmp_path / "run"
    assert run_cli(ENTRY, _seeds_args(synthetic_root, ref)).returncode == 0
    run_killed(ENTRY, _seeds_args(synthetic_root, out), point)
    killed_in = out / f"seed{point.nth}"
    assert (killed_in / "train.progress.pkl").exists()
    res = run_cli(ENTRY, _seeds_args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    for seed in (1, 2):
        _same_policy(out / f"seed{seed}", ref / f"seed{seed}")
    summary = lambda p: json.loads((p / "seeds.json").read_text())["summary"]  # noqa: E731
    assert summary(out) == summary(ref)
    assert not (killed_in / "train.progress.pkl").exists()


def test_auto_resume_continues_only_the_same_options(tmp_path: Path) -> None:
    """``resume="auto"`` (a journalled task run again): the saved state if its options are
    these, else the file is discarded and training starts afresh."""
    import pickle

    from vsg_sim.rl.train_progress import PROGRESS_KIND, PPOProgress

    saved = PPOProgress(tmp_path, {"seed": 1})
    header = {"config_hash": saved.config_hash, "config": saved.options}
    blob = {"kind": PROGRESS_KIND, "header": header, "timesteps": 128}
    saved.path.write_bytes(pickle.dumps(blob))
    state = PPOProgress(tmp_path, {"seed": 1}, resume="auto").start()
    assert state is not None and state["timesteps"] == 128
    assert PPOProgress(tmp_path, {"seed": 2}, resume="auto").start() is None
    assert not saved.path.exists()


def test_sigint_stops_cleanly_and_resume_gives_the_same_policy(
    reference: Path, synthetic_root: Path, tmp_path: Path
) -> None:
    """Ctrl-C after the first checkpoint: exit 130 with one line saying what is kept, no
    traceback; --resume gives the uninterrupted run's policy."""
    out = tmp_path / "ppo"
    point = KillPoint(SAVE, 1, "after", signal.SIGINT)
    res = run_killed(ENTRY, _args(synthetic_root, out), point)
    assert res.returncode == 130, res.stderr
    assert "interrupted by SIGINT: the run at its last checkpoint is kept in" in res.stderr
    assert "Traceback" not in res.stderr and not (out / "policy.pt").exists()
    res = run_cli(ENTRY, _args(synthetic_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    _same_policy(out, reference)
